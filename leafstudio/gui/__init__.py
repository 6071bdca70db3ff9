"""LeafStudio's desktop application (PySide6 + pyqtgraph + moderngl).

State flows one way: panels edit the :class:`~leafstudio.gui.document.LeafDocument`, the
document says what changed, and the 3D view and the plots redraw from it.
"""

__all__: list[str] = []
