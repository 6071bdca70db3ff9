#version 330 core
// Shadow pass: the leaf's silhouette projected along the sun onto the ground (coverage 1
// where the leaf is). ALPHA_TEST cuts the blade out of its texture as the colour pass
// does, so the shadow has the leaf's true outline (teeth, holes).

uniform sampler2D u_texture;
in vec2 v_uv;
out float f_cover;

void main() {
#ifdef ALPHA_TEST
    if (texture(u_texture, v_uv).a < 0.5) discard;
#endif
    f_cover = 1.0;
}
