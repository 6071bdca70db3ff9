#version 330 core
// A bare instanced draw of leaf triangles (the plant benchmark's ceiling): one matrix per
// instance, one shared view-projection, no shading.

uniform mat4 u_view_proj;
in mat4 u_model;  // per instance: leaf-local -> rest frame
in vec3 in_position;

void main() {
    gl_Position = u_view_proj * (u_model * vec4(in_position, 1.0));
}
