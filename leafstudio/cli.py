"""The ``leafstudio`` command line.

``leafstudio digitize`` builds leaf models from scans (with a CSV of measurements),
``leafstudio sheet`` writes a contact sheet of what the digitizer found, and
``leafstudio motion`` prints a leaf's pose over time (eq. 9-13) as CSV; with ``--model`` in
that model's own wind, with its blade's deformation weights.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

import numpy as np

from leafstudio import __version__
from leafstudio.motion import MotionParams, leaf_pose, motion_pose, wind_response
from leafstudio.noise import METHODS, NoiseChannel

__all__ = [
    "MAX_FRAMES",
    "MAX_SEED",
    "SUBCOMMANDS",
    "build_parser",
    "main",
]

#: Most rows the ``motion`` subcommand prints (an hour at 277 fps; about 10 s and 0.5 GB).
#: Its span is at most :data:`leafstudio.render_cli.MAX_SECONDS` (an hour) too.
MAX_FRAMES = 1_000_000
#: Largest ``--seed`` of ``motion``: the roll channel gets seed + 2, below 2**63.
MAX_SEED = 2**63 - 3


class _OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit code 2.

    ``PROG: error: MESSAGE (see PROG -h)``, without the usage block argparse prints first;
    its subcommands' parsers are of this class too.
    """

    def error(self, message: str) -> NoReturn:
        """Print `message` as one line on stderr and exit with code 2."""
        text = " ".join(message.split())
        if len(text) > 300:
            text = text[:300] + "..."
        self.exit(2, f"{self.prog}: error: {text} (see {self.prog} -h)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``leafstudio`` and its subcommands."""
    parser: argparse.ArgumentParser = _OneLineParser(
        prog="leafstudio",
        usage="%(prog)s [FILE]\n       %(prog)s [-h] [--version] COMMAND ...",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="LeafStudio: a scanned leaf becomes a 3D leaf moving in the wind.\n"
        "\n"
        "With no arguments, leafstudio opens the application on the bundled sample leaf.\n"
        "leafstudio FILE opens FILE in the application: a scan (an image of a leaf; the\n"
        "leaf builds itself from it) or a saved .json leaf model.\n"
        "\n"
        "The commands below work headless (no display needed).",
        epilog="examples:\n"
        "  leafstudio                      open the application on the sample leaf\n"
        "  leafstudio scan.jpg             open a scan in the application\n"
        "  leafstudio leaf.json            open a saved leaf model in the application\n"
        "  leafstudio digitize scan.jpg -o models --csv leaves.csv\n"
        "  leafstudio render leaf.json -o leaf.mp4\n"
        "  leafstudio COMMAND -h           help on one command",
    )
    parser.add_argument("--version", action="version", version=f"leafstudio {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", prog="leafstudio")
    _add_motion_parser(commands)
    _add_digitize_parser(commands)
    _add_export_parser(commands)
    from leafstudio.render_cli import add_render_parser

    add_render_parser(commands)
    _add_sheet_parser(commands)
    return parser


def _add_motion_parser(commands: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    motion = commands.add_parser(
        "motion",
        help="print a leaf's pose over time as CSV (paper eq. 9-13)",
        description="Print x, y, R (degrees), Sx, Sy (cm) and Nx, Ny, NR per frame as CSV.",
    )
    motion.add_argument(
        "--seconds", type=float, default=10.0, help="clip length, at most 3600 (default 10)"
    )
    motion.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    motion.add_argument(
        "--hurst", type=float, help="H of all three channels (default: per channel)"
    )
    motion.add_argument(
        "--method", choices=METHODS, help="noise generator of all three channels (default rmd)"
    )
    motion.add_argument("--seed", type=int, help="seed of the x channel (y, roll get seed+1, +2)")
    motion.add_argument("--helix", type=float, help="helix coupling a of eq. (13) (default 0.5)")
    motion.add_argument(
        "--model",
        metavar="FILE",
        help="start from this leaf model's own motion (its wind and blade deformation): print "
        "the pose in its wind, plus the deformation weights and the wind speed as columns",
    )


def _add_digitize_parser(commands: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    digitize = commands.add_parser(
        "digitize",
        help="build leaf models from scans and write their measurements as CSV",
        description="Build a leaf model from each scan (one self-contained JSON per leaf, "
        "texture embedded) and one CSV row of measurements per leaf, written as each scan "
        "finishes. Files that fail are reported, listed in failures.csv and skipped; the exit "
        "code is then 2. See docs/batch.md.",
    )
    digitize.add_argument(
        "scans",
        nargs="+",
        metavar="SCAN",
        help="image files, folders (their image files) or globs ('**' for any depth)",
    )
    digitize.add_argument("-o", "--out-dir", default=".", help="folder for the models (default .)")
    scale = digitize.add_mutually_exclusive_group()
    scale.add_argument("--dpi", type=float, help="the scanner's resolution, if known")
    scale.add_argument("--px-per-cm", type=float, help="pixels per centimetre, if known")
    digitize.add_argument(
        "--reference-square-cm",
        type=float,
        metavar="CM",
        help="side of a reference square (white, black or grey card) laid beside the leaves: "
        "found, it gives the scale (--dpi and --px-per-cm still win)",
    )
    digitize.add_argument(
        "--corrections",
        metavar="MODEL.json",
        help="apply the hand corrections saved in this leaf model (made in the app on the "
        "same scan) to its leaf",
    )
    digitize.add_argument("--all", action="store_true", help="every leaf, not just the largest")
    digitize.add_argument("--csv", metavar="FILE", help="write the measurements here (- = stdout)")
    digitize.add_argument("--tolerance-mm", type=float, help="outline simplification tolerance")
    digitize.add_argument(
        "--full-resolution",
        action="store_true",
        help="work scans over 12 Mpx at their own resolution, not on a half-size copy (slower)",
    )
    digitize.add_argument(
        "--recursive", action="store_true", help="take the images in the folders' subfolders too"
    )
    digitize.add_argument(
        "--resume",
        action="store_true",
        help="skip the scans a killed or finished run already did with the same settings "
        "(journal: CSV.done beside --csv, else digitize.done in the models folder)",
    )
    digitize.add_argument(
        "-j",
        "--jobs",
        type=int,
        metavar="N",
        help="scans built at once, in worker processes (default: every core)",
    )
    digitize.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="build the scans on the workers of this Dask cluster (tcp://HOST:PORT, or a "
        "scheduler file) and write their models and rows here (see docs/batch.md)",
    )


def _add_export_parser(commands: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    export = commands.add_parser(
        "export",
        help="export a leaf model or a plant as binary glTF 2.0 with its wind motion baked in",
        description="Write LEAF.json as a .glb: the textured blade, the petiole, and the "
        "motion of eq. (9)-(13) as a keyframed animation, for Blender, three.js or a game engine. "
        "A plant file (docs/plant.md) gives its stem and every leaf in its coherent wind, each "
        "leaf rigid (no blade bending); --loop loops every leaf.",
    )
    export.add_argument("model", metavar="LEAF.json", help="a leaf model file or a plant file")
    export.add_argument("-o", "--out", required=True, metavar="LEAF.glb", help="the .glb to write")
    export.add_argument(
        "--seconds", type=float, default=10.0, help="animation length, at most 3600 (default 10)"
    )
    export.add_argument("--fps", type=float, default=30.0, help="keyframes per second (default 30)")
    export.add_argument(
        "--loop",
        action="store_true",
        help="make a seamless loop of --seconds: the key at --seconds equals the first (every "
        "channel and the gusts loop, and for a leaf every mode of the blade too; a plant's "
        "leaves are rigid); --seconds x --fps must be whole",
    )


def _add_sheet_parser(commands: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    sheet = commands.add_parser(
        "sheet",
        help="write a contact sheet (PNG) of the digitizer's overlays for many scans",
        description="Digitize each scan and write one image of the overlays, a tile per scan. "
        "Scans that fail are reported on stderr and get a grey tile; the exit code is then 2.",
    )
    sheet.add_argument("scans", nargs="+", metavar="SCAN", help="image files")
    sheet.add_argument(
        "-o", "--out", required=True, help="the image to write (.png, .jpg, .tif, .bmp, .webp)"
    )


def _motion_params(args: argparse.Namespace) -> MotionParams:
    params = MotionParams()
    if args.model is not None:
        from leafstudio.io import load_leaf

        params = load_leaf(args.model).motion
    channels = {}
    for offset, name in enumerate(("channel_x", "channel_y", "channel_roll")):
        channel: NoiseChannel = getattr(params, name)
        channels[name] = dataclasses.replace(
            channel,
            hurst=channel.hurst if args.hurst is None else args.hurst,
            method=channel.method if args.method is None else args.method,
            seed=channel.seed if args.seed is None else args.seed + offset,
        )
    helix = params.helix_coupling if args.helix is None else args.helix
    return params.with_changes(helix_coupling=helix, **channels)


def _run_motion(args: argparse.Namespace) -> int:
    from leafstudio.render_cli import check_seconds_fps

    frames = check_seconds_fps(args.seconds, args.fps, MAX_FRAMES, endpoint=True)
    if args.seed is not None and not 0 <= args.seed <= MAX_SEED:
        digits = str(args.seed)
        shown = digits if len(digits) <= 40 else f"a {len(digits)}-digit number"
        raise ValueError(f"--seed: must be in [0, 2**63 - 3], got {shown}")
    params = _motion_params(args)
    t = np.arange(frames) / args.fps
    extra: list[np.ndarray] = []
    header = "t_s,x_deg,y_deg,roll_deg,shift_x_cm,shift_y_cm,noise_x,noise_y,noise_roll"
    if args.model is None:
        pose = leaf_pose(params, t)
    else:  # the model's own wind and blade
        pose, weights = motion_pose(params, t)
        wind = wind_response(params.wind, t)
        header += ",bend_rad,fold_rad,flutter_sin_cm,flutter_cos_cm,wind_m_s"
        extra = [weights.bend_rad, weights.fold_rad, weights.flutter_sin_cm]
        extra += [weights.flutter_cos_cm, wind.speed_m_s]
    out = sys.stdout
    out.write(header + "\n")
    columns = np.column_stack(
        [
            t,
            np.degrees(pose.angle_x_rad),
            np.degrees(pose.angle_y_rad),
            np.degrees(pose.roll_rad),
            pose.shift_x_cm,
            pose.shift_y_cm,
            pose.noise_x,
            pose.noise_y,
            pose.noise_roll,
            *extra,
        ]
    )
    np.savetxt(out, columns, delimiter=",", fmt="%.6f")
    return 0


def _run_digitize(args: argparse.Namespace) -> int:
    from leafstudio.batch import run_digitize

    return run_digitize(
        args.scans,
        out_dir=args.out_dir,
        dpi=args.dpi,
        px_per_cm=args.px_per_cm,
        all_leaves=args.all,
        csv_path=args.csv,
        tolerance_mm=args.tolerance_mm,
        full_resolution=args.full_resolution,
        reference_square_cm=args.reference_square_cm,
        corrections_path=args.corrections,
        jobs=args.jobs,
        resume=args.resume,
        recursive=args.recursive,
        scheduler=args.scheduler,
    )


def _run_export(args: argparse.Namespace) -> int:
    from leafstudio.io import export_gltf, load_leaf
    from leafstudio.io.gltf import MAX_KEYFRAMES
    from leafstudio.io.gltf_plant import is_plant_file
    from leafstudio.render_cli import check_seconds_fps, living_options

    check_seconds_fps(args.seconds, args.fps, MAX_KEYFRAMES, endpoint=True)
    if is_plant_file(args.model):
        return _run_export_plant(args)
    model = load_leaf(args.model)
    options = living_options(model, seconds=args.seconds, fps=args.fps, loop=args.loop)
    export_gltf(model, args.out, **options)
    print(f"wrote {args.out}")
    return 0


def _run_export_plant(args: argparse.Namespace) -> int:
    """``export PLANT.json``: the plant's leaves, stem and coherent wind as one ``.glb``."""
    from leafstudio.io import LeafModelError, export_plant_gltf, load_plant

    plant = load_plant(args.model)
    loop_s = float(args.seconds) if args.loop else None  # --loop: a loop of --seconds
    try:
        export_plant_gltf(
            plant, args.model, args.out, seconds=args.seconds, fps=args.fps, loop_s=loop_s
        )
    except LeafModelError:
        raise  # names the plant file and the leaf file already
    except ValueError as error:  # the wind or the keyframes: say which plant
        raise ValueError(f"{Path(args.model).name}: {error}") from error
    print(f"wrote {args.out}")
    return 0


def _run_render(args: argparse.Namespace) -> int:
    from leafstudio.render_cli import run_render

    return run_render(
        args.model,
        args.out,
        seconds=args.seconds,
        fps=args.fps,
        size=args.size,
        t=args.t,
        loop=args.loop,
    )


def _run_sheet(args: argparse.Namespace) -> int:
    from leafstudio.digitize.overlay import contact_sheet

    lines = contact_sheet(args.scans, args.out)
    for line in lines:
        if line.ok:
            print(line.text)
        else:
            print(f"leafstudio sheet: {line.text}", file=sys.stderr)
    failed = sum(not line.ok for line in lines)
    if failed:
        print(
            f"leafstudio sheet: wrote {args.out}; {failed} of {len(lines)} scans failed",
            file=sys.stderr,
        )
        return 2
    return 0


SUBCOMMANDS = ("motion", "digitize", "export", "render", "sheet")

#: The function that runs each subcommand on its parsed arguments and returns the exit code.
_RUNNERS: dict[str, Callable[[argparse.Namespace], int]] = {
    "motion": _run_motion,
    "digitize": _run_digitize,
    "export": _run_export,
    "render": _run_render,
    "sheet": _run_sheet,
}


def _opens_gui(arguments: Sequence[str]) -> bool:
    """Whether `arguments` open the application: none, or one that is no option or subcommand."""
    return not arguments or (
        len(arguments) == 1 and not arguments[0].startswith("-") and arguments[0] not in SUBCOMMANDS
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``leafstudio`` with `argv` (default: the process's arguments); return the exit code.

    No arguments open the desktop application on the bundled sample leaf; one argument that is
    neither an option nor a subcommand opens that scan or leaf model in the application.
    """
    arguments = list(sys.argv[1:] if argv is None else argv)
    if _opens_gui(arguments):
        from leafstudio.gui.app import main as gui_main

        return gui_main(arguments)
    parser = build_parser()
    args = parser.parse_args(arguments)
    runner = _RUNNERS.get(args.command)
    try:
        if runner is not None:
            return runner(args)
    except (ValueError, OSError, OverflowError, MemoryError) as error:
        print(f"leafstudio {args.command}: {error}", file=sys.stderr)
        return 2
    parser.error(f"unknown command {args.command!r}")
    return 2  # pragma: no cover - parser.error exits
