#version 330
// Placeholder leaf shader of the GUI (used until leafstudio.render is available).
uniform mat4 mvp;
in vec3 in_position;
in vec2 in_uv;
out vec2 v_uv;
void main() {
    v_uv = in_uv;
    gl_Position = mvp * vec4(in_position, 1.0);
}
