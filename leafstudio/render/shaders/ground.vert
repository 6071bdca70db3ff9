#version 330 core
// The ground: a horizontal plane under the leaf, receiving the leaf's shadow.

uniform mat4 u_view_proj;  // rest frame -> clip (camera)

in vec3 in_position;
out vec3 v_world;

void main() {
    v_world = in_position;
    gl_Position = u_view_proj * vec4(in_position, 1.0);
}
