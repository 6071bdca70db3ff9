#version 330 core
// The ground: a matte plane lit by sun and sky, darkened by the leaf's soft shadow,
// fading into the background with distance so the plane has no visible edge.
//
// SHADOW_RECEIVER  this part of the ground can be in the leaf's shadow: the leaf's
//                  silhouette projected along the sun onto this plane and blurred by the
//                  penumbra's width (LeafRenderer._shadow_pass), read with one bilinear
//                  lookup. For a plane receiver that is what a shadow map filtered by PCF
//                  gives, at a fraction of the cost on a software rasteriser. The rest of
//                  the ground is drawn without the lookup.
// The lit and umbra colours come encoded from the CPU.

#ifdef SHADOW_RECEIVER
uniform sampler2D u_shadow;   // blurred leaf coverage over u_region
uniform bool u_shadow_on;
uniform vec4 u_region;        // ground (x0, z0, width, depth) the texture covers
uniform vec3 u_umbra_srgb;    // the ground in the leaf's umbra
#endif
uniform vec3 u_lit_srgb;      // the ground in full sun
uniform vec3 u_background;    // sRGB
uniform vec2 u_centre;        // (x, z) the fade is centred on
uniform vec2 u_fade;          // fade from radius u_fade.x to u_fade.y

in vec3 v_world;
out vec4 f_color;

void main() {
    vec3 colour = u_lit_srgb;
#ifdef SHADOW_RECEIVER
    vec2 uv = (v_world.xz - u_region.xy) / u_region.zw;
    colour = mix(u_lit_srgb, u_umbra_srgb, texture(u_shadow, uv).r);
#endif
    float fade = smoothstep(u_fade.x, u_fade.y, length(v_world.xz - u_centre));
    // Half a level of deterministic dither hides the 8-bit bands of the long, soft fade.
    float dither = fract(52.9829189 * fract(dot(gl_FragCoord.xy, vec2(0.06711056, 0.00583715))));
    f_color = vec4(mix(colour, u_background, fade) + (dither - 0.5) / 255.0, 1.0);
}
