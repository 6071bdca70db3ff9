#version 330 core
// The leaf's vertices: the blade, and the petiole (with PETIOLE defined), posed by the
// rigid transform of the paper's eq. (9)-(13), M = T(Sx, Sy, 0) Ry(x) Rx(y) Rz(R).
//
// PETIOLE     the tube carries in_arc, the arc-length fraction s along its centreline
//             (0 at the free base, 1 at the junction with the blade). The paper moves the
//             petiole rigidly with the blade; LeafStudio bends it instead: each vertex
//             blends its rest and posed positions with w = smoothstep(0, 1, s), so the
//             base stays where it is (w(0) = 0), the top stays on the blade (w(1) = 1)
//             and, as w'(0) = w'(1) = 0, the tube leaves the twig and meets the blade
//             without a kink. u_rigid = true restores the paper's single matrix.
// SHADOW      the shadow pass: position (and uv for the blade's cut-out) only.
// DEFORM      the blade bends (geometry/deform.py, docs/motion-beyond.md): in_d0..in_d5 are
//             the six mode fields D_k (leaf-frame cm per unit weight), in_n0..in_n5 their
//             normal fields N_k, u_weights the six weights w_k(t). Before the pose, in the
//             leaf frame: p = p0 + sum w_k D_k, n = normalize(n0 + sum w_k N_k). The petiole
//             has the blade's fields on its taper (zero on the tube), so it blends the
//             deformed point and the blade stays attached. Without DEFORM the program is
//             the rigid one, unchanged (the renderer uses it whenever every weight is 0).
//
// Lighting is evaluated here, per vertex, for both sides of the surface: one directional
// sun plus a sky/ground hemisphere, and (blade only) the sun's light transmitted through
// the blade when it shines on the other side. The rigid blade is flat and the sun
// directional, so per-vertex diffuse light is exact (a bent blade's varies smoothly over its
// ~1000 vertices, and follows the bend through N_k); per-pixel work is then one texture lookup and a
// multiply, which keeps a software rasteriser fast. The light factor is passed gamma-
// encoded (^1/2.2), so the fragment shader multiplies it straight onto the sRGB texel:
// encode(albedo * light) = encode(albedo) * encode(light) for a power-law encoding.

uniform mat4 u_model;      // leaf-local -> rest frame (the pose)
uniform mat4 u_view_proj;  // rest frame -> clip space (the camera's, or the shadow's)
uniform bool u_rigid;
#ifndef SHADOW
uniform vec3 u_eye;            // camera position, rest frame
uniform vec3 u_sun_dir;        // unit vector towards the sun
uniform vec3 u_sun_rgb;        // linear radiance of the sun
uniform vec3 u_sky_rgb;        // hemisphere ambient from above
uniform vec3 u_bounce_rgb;     // hemisphere ambient from below (the ground)
uniform float u_translucency;  // fraction of the sun transmitted through the blade
#endif

in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
#ifdef PETIOLE
in float in_arc;
#endif
#ifdef DEFORM
uniform float u_weights[6];
in vec3 in_d0;
in vec3 in_d1;
in vec3 in_d2;
in vec3 in_d3;
in vec3 in_d4;
in vec3 in_d5;
#ifndef SHADOW
in vec3 in_n0;
in vec3 in_n1;
in vec3 in_n2;
in vec3 in_n3;
in vec3 in_n4;
in vec3 in_n5;
#endif
#endif

out vec2 v_uv;
#ifndef SHADOW
out vec3 v_light_front;  // encoded light on the side the normal points to (gl_FrontFacing)
out vec3 v_light_back;   // ... on the other side, lit with the flipped normal
out vec2 v_spec;         // sun highlight (front, back)
#endif

#ifndef SHADOW
// Transmitted light is yellow-green: the blade absorbs red and blue (chlorophyll).
const vec3 TRANSMIT_TINT = vec3(1.05, 1.25, 0.45);

vec3 side_light(vec3 n, vec3 view, out float spec) {
    float ndl = dot(n, u_sun_dir);
    vec3 light = mix(u_bounce_rgb, u_sky_rgb, 0.5 + 0.5 * n.y) + u_sun_rgb * max(ndl, 0.0);
#ifndef PETIOLE
    light += u_translucency * TRANSMIT_TINT * u_sun_rgb * max(-ndl, 0.0);
#endif
    vec3 h = normalize(u_sun_dir + view);
    spec = ndl > 0.0 ? pow(max(dot(n, h), 0.0), 48.0) : 0.0;
    return pow(light, vec3(1.0 / 2.2));
}
#endif

void main() {
#ifdef DEFORM
    vec3 local = in_position + u_weights[0] * in_d0 + u_weights[1] * in_d1
        + u_weights[2] * in_d2 + u_weights[3] * in_d3 + u_weights[4] * in_d4
        + u_weights[5] * in_d5;
#ifndef SHADOW
    vec3 local_normal = in_normal + u_weights[0] * in_n0 + u_weights[1] * in_n1
        + u_weights[2] * in_n2 + u_weights[3] * in_n3 + u_weights[4] * in_n4
        + u_weights[5] * in_n5;
#endif
#else
    vec3 local = in_position;
#ifndef SHADOW
    vec3 local_normal = in_normal;
#endif
#endif
    vec4 rest = vec4(local, 1.0);
    vec4 posed = u_model * rest;
#ifdef PETIOLE
    float w = u_rigid ? 1.0 : smoothstep(0.0, 1.0, in_arc);
    vec4 world = mix(rest, posed, w);
#else
    vec4 world = posed;
#endif
    v_uv = in_uv;
#ifndef SHADOW
    vec3 normal = mat3(u_model) * local_normal;
#ifdef PETIOLE
    normal = mix(local_normal, normal, w);
#endif
    normal = normalize(normal);
    vec3 view = normalize(u_eye - world.xyz);
    float spec_front;
    float spec_back;
    v_light_front = side_light(normal, view, spec_front);
    v_light_back = side_light(-normal, view, spec_back);
    v_spec = vec2(spec_front, spec_back);
#endif
    gl_Position = u_view_proj * world;
}
