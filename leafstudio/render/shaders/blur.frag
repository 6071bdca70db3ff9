#version 330 core
// One direction of a separable Gaussian blur, zero outside the texture (scipy's
// mode="constant"): two passes turn the leaf's sharp silhouette into the shadow's penumbra.
// Weights w[0..radius] come normalised from the CPU (renderer.gaussian_weights).

#define MAX_RADIUS 64

uniform sampler2D u_source;
uniform ivec2 u_axis;  // (1, 0): along rows; (0, 1): along columns
uniform int u_radius;
uniform float u_weights[MAX_RADIUS + 1];
out float f_value;

void main() {
    ivec2 size = textureSize(u_source, 0);
    ivec2 p = ivec2(gl_FragCoord.xy);
    float sum = u_weights[0] * texelFetch(u_source, p, 0).r;
    for (int i = 1; i <= u_radius; ++i) {
        ivec2 ahead = p + i * u_axis;
        ivec2 behind = p - i * u_axis;
        if (all(lessThan(ahead, size))) sum += u_weights[i] * texelFetch(u_source, ahead, 0).r;
        if (all(greaterThanEqual(behind, ivec2(0)))) {
            sum += u_weights[i] * texelFetch(u_source, behind, 0).r;
        }
    }
    f_value = sum;
}
