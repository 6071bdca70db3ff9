#version 330 core
// The leaf's colour: the scanned texture (paper section 1: the scan gives the leaf its
// natural look) times the light the vertex shader worked out for the side being seen.
//
// Blade (default): cut out of the texture's alpha (the tissue mask); double-sided. The
// underside (gl_FrontFacing false: the mesh is counter-clockwise seen from +Y, the top)
// takes the flipped normal's light and a paler, less saturated colour, as a real leaf's
// abaxial side has (its spongy mesophyll scatters more light and shows less chlorophyll).
// PETIOLE: the tube, opaque, coloured by the scan along the petiole.

uniform sampler2D u_texture;   // the scan, sRGB values as they are (not decoded)
uniform vec3 u_sun_srgb;       // the sun's colour, encoded, for the highlight
uniform float u_underside_saturation;
uniform float u_underside_lift;  // encoded brightening of the underside
uniform bool u_alpha_to_coverage;

in vec2 v_uv;
in vec3 v_light_front;
in vec3 v_light_back;
in vec2 v_spec;
out vec4 f_color;

void main() {
    vec4 tex = texture(u_texture, v_uv);
    vec3 albedo = tex.rgb;
#ifdef PETIOLE
    float alpha = 1.0;
    vec3 light = gl_FrontFacing ? v_light_front : 0.5 * v_light_back;  // into the tube's end
    float highlight = gl_FrontFacing ? 0.05 * v_spec.x : 0.0;
#else
    float alpha = tex.a;
    float edge = max(fwidth(alpha), 1e-4);
    if (u_alpha_to_coverage) {
        // Sharpen the alpha to about one pixel of ramp, so alpha-to-coverage gives an
        // anti-aliased edge at the 0.5 iso-line instead of a blurry fringe.
        alpha = (alpha - 0.5) / edge + 0.5;
        if (alpha <= 0.0) discard;
    } else {
        if (alpha < 0.5) discard;
        alpha = 1.0;  // a kept fragment covers its pixel
    }
    vec3 light = v_light_front;
    float highlight = 0.10 * v_spec.x;  // the waxy cuticle of the upper side
    if (!gl_FrontFacing) {
        float luma = dot(albedo, vec3(0.2126, 0.7152, 0.0722));
        albedo = mix(vec3(luma), albedo, u_underside_saturation) * u_underside_lift;
        light = v_light_back;
        highlight = 0.03 * v_spec.y;
    }
#endif
    vec3 colour = albedo * light + highlight * u_sun_srgb;
    f_color = vec4(clamp(colour, 0.0, 1.0), clamp(alpha, 0.0, 1.0));
}
