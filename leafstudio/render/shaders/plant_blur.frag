#version 330 core
// One pass of a separable Gaussian blur of the plant's ground silhouette, on the GPU
// (plant_renderer.py): scipy.ndimage.gaussian_filter(..., mode="constant")'s 1-D kernel
// (weights from the CPU), one texel per tap, zero outside the texture. Run along x into a
// float texture, then along y into the 8-bit texture the ground samples, it gives the CPU
// blur (ShadowTextures.blur) without reading the silhouette back, a read that stalls the
// software rasteriser's pipeline every frame.
//
// RADIUS  taps -RADIUS .. RADIUS (a constant: the loop unrolls).

uniform sampler2D u_source;
uniform ivec2 u_step;                   // (1, 0) or (0, 1)
uniform float u_weights[2 * RADIUS + 1];  // u_weights[k + RADIUS] for offset k
out float f_value;

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    ivec2 last = textureSize(u_source, 0) - 1;
    float sum = 0.0;
    for (int k = -RADIUS; k <= RADIUS; ++k) {
        ivec2 q = p + k * u_step;
        float inside = float(q == clamp(q, ivec2(0), last));
        sum += inside * u_weights[k + RADIUS] * texelFetch(u_source, clamp(q, ivec2(0), last), 0).r;
    }
    f_value = sum;
}
