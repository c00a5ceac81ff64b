// Equirect (lat-long) lookup, the mapping of docs/environment-maps.md and
// prtkit.lights.envmap.sample_equirect (three.js's equirectUv):
//
//     u = atan(z, x) / 2pi + 1/2       (centre column looks along +X)
//     v = acos(y) / pi                 (v = 0 at the top row, +Y)
//
// Bilinear by hand with texelFetch, texel centres at (i + 1/2) / W, wrapping
// in azimuth and clamping at the poles, exactly as sample_equirect does.  By
// hand because hardware filtering of 32-bit float textures is optional in
// WebGL2 (OES_texture_float_linear) and its weights are only 8-bit on some
// GPUs; the texture must be uploaded with row 0 = the image's top row.

const float PRT_PI = 3.141592653589793;

vec2 prtEquirectUv(vec3 d) {
    float u = fract(atan(d.z, d.x) / (2.0 * PRT_PI) + 0.5);
    float v = acos(clamp(d.y, -1.0, 1.0)) / PRT_PI;
    return vec2(u, v);
}

vec3 prtSampleEquirect(sampler2D tex, vec3 d) {
    ivec2 size = textureSize(tex, 0);
    vec2 uv = prtEquirectUv(d);
    float x = uv.x * float(size.x) - 0.5;
    float y = clamp(uv.y * float(size.y) - 0.5, 0.0, float(size.y - 1));
    float x0f = floor(x);
    float y0f = floor(y);
    float fx = x - x0f;
    float fy = y - y0f;
    // x0 >= -1, so adding one width keeps % on non-negative operands (GLSL
    // leaves % of negatives undefined).
    int x0 = (int(x0f) + size.x) % size.x;
    int x1 = (x0 + 1) % size.x;
    int y0 = min(int(y0f), size.y - 1);
    int y1 = min(y0 + 1, size.y - 1);
    vec3 top = mix(texelFetch(tex, ivec2(x0, y0), 0).rgb, texelFetch(tex, ivec2(x1, y0), 0).rgb, fx);
    vec3 bot = mix(texelFetch(tex, ivec2(x0, y1), 0).rgb, texelFetch(tex, ivec2(x1, y1), 0).rgb, fx);
    return mix(top, bot, fy);
}
