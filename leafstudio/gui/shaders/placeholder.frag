#version 330
uniform sampler2D leaf_texture;
uniform float shade;        // Lambert term of the blade normal, two-sided
uniform vec3 flat_colour;   // used where the texture is transparent
uniform bool use_texture;
in vec2 v_uv;
out vec4 frag_colour;
void main() {
    vec4 texel = use_texture ? texture(leaf_texture, v_uv) : vec4(flat_colour, 1.0);
    vec3 base = texel.a > 0.1 ? texel.rgb : flat_colour;
    frag_colour = vec4(base * shade, 1.0);
}
