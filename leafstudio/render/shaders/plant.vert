#version 330 core
// The plant view's rigid blade, instanced (plant_renderer.py): a cheaper scene.vert.
//
// The plant view's blade is flat (every normal is the leaf frame's +Y) and rigid, and the
// sun is directional, so the blade's diffuse light -- sun, sky/ground hemisphere and the
// transmitted sun, both sides, gamma-encoded, exactly scene.vert's side_light() terms --
// is one value per leaf. The CPU works it out once per instance (PlantRenderer, vectorised)
// and passes it as per-instance attributes, flat to the fragment shader; only the sun's
// highlight, which depends on the view direction, is evaluated here per vertex, as
// scene.vert does. The outputs are those leaf.frag reads (the light ones flat).
//
// SHADOW  the shadow pass: position and uv (for the cut-out) only.

uniform mat4 u_view_proj;  // rest frame -> clip space (the camera's, or the shadow's)
#ifndef SHADOW
uniform vec3 u_eye;        // camera position, rest frame
uniform vec3 u_sun_dir;    // unit vector towards the sun
#endif

in mat4 u_model;           // per instance: leaf-local -> rest frame (posed)
in vec3 in_position;
in vec2 in_uv;
#ifndef SHADOW
in vec3 in_light_front;    // per instance: encoded light on the blade's upper side
in vec3 in_light_back;     // ... on its underside
#endif

out vec2 v_uv;
#ifndef SHADOW
flat out vec3 v_light_front;
flat out vec3 v_light_back;
out vec2 v_spec;           // sun highlight (front, back)
#endif

void main() {
    vec4 world = u_model * vec4(in_position, 1.0);
    v_uv = in_uv;
#ifndef SHADOW
    vec3 normal = normalize(u_model[1].xyz);  // the blade's +Y, posed
    vec3 view = normalize(u_eye - world.xyz);
    vec3 h = normalize(u_sun_dir + view);
    float ndl = dot(normal, u_sun_dir);
    float ndh = dot(normal, h);
    v_spec = vec2(ndl > 0.0 ? pow(max(ndh, 0.0), 48.0) : 0.0,
                  ndl < 0.0 ? pow(max(-ndh, 0.0), 48.0) : 0.0);
    v_light_front = in_light_front;
    v_light_back = in_light_back;
#endif
    gl_Position = u_view_proj * world;
}
