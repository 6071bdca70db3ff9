#version 330 core
// A triangle that covers the whole viewport, made from gl_VertexID alone (no vertex buffer):
// the blur passes run its fragment shader once per texel of their target.

void main() {
    vec2 corner = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);
    gl_Position = vec4(corner * 2.0 - 1.0, 0.0, 1.0);
}
