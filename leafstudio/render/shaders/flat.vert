#version 330 core
// A bare draw of the leaf's triangles (the benchmark's ceiling): one matrix, no shading.

uniform mat4 u_mvp;
in vec3 in_position;

void main() {
    gl_Position = u_mvp * vec4(in_position, 1.0);
}
