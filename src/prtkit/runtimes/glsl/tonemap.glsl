// Tone map shared by every prtkit pass: exposure, then clamp, then sRGB.
//
//     display = srgb(clamp(radiance * 2^EV, 0, 1))
//
// The same operator as `prtkit relight -o x.ply` and prtkit.render.gl.tone_map
// (numpy), so a rendered pixel and a relit vertex colour agree to 8-bit
// rounding.  uExposureScale is 2^EV (computed on the CPU, where pow is exact).

vec3 prtLinearToSrgb(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    // IEC 61966-2-1; step() picks the power branch above the linear toe.
    vec3 lo = 12.92 * c;
    vec3 hi = 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055;
    return mix(lo, hi, step(vec3(0.0031308), c));
}

// uOutputLinear != 0 skips the tone map (HDR output and tests): the result
// is radiance * 2^EV, unclamped, linear.
vec3 prtToneMap(vec3 radiance, float exposureScale, int outputLinear) {
    vec3 v = radiance * exposureScale;
    return outputLinear != 0 ? v : prtLinearToSrgb(v);
}
