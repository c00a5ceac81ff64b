// The data layer of `prtkit render` and the web viewer: each vertex's PRT data lives in RGBA32F textures and
// the SH light in a packed vec4 uniform (GLSL 3.30 and WebGL2 have no storage buffers).  These accessors
// read them into the values and arrays that the shared functions of prtkit.glsl take; the arithmetic itself
// (SH, T.L, CPCA, glossy, LDPRT) lives there alone, beside the engine runtime's storage-buffer layer.

// Texel t of a texture `width` texels wide, read row-major by index (index t at (t % width, t / width)).
vec4 prtTexel(highp sampler2D tex, int width, int t) {
    return texelFetch(tex, ivec2(t % width, t / width), 0);
}

// Float i of the floats packed four a texel from texel `base` on.
float prtTexelValue(highp sampler2D tex, int width, int base, int i) {
    vec4 q = prtTexel(tex, width, base + i / 4);
    int c = i - 4 * (i / 4);
    return c == 0 ? q.x : (c == 1 ? q.y : (c == 2 ? q.z : q.w));
}

#ifdef PRT_QUADS
// The SH light, uLight[c * PRT_QUADS + j] = (L[4j .. 4j+3, c]), zero padded past order^2: each colour starts
// on a vec4, so the CPU packs it as it packs the transfer.
uniform vec4 uLight[3 * PRT_QUADS];

#ifdef PRT_N2
// Coefficients 0 .. PRT_N2-1 of the light as RGB (PRT_N2 <= 4 * PRT_QUADS), the form prtLdprtLobe takes.  A texel at a time with constant
// swizzles: compilers that do not unroll (SwiftShader's) pay dearly for a vector indexed by a variable.
void prtUniformLight(out vec3 light[PRT_N2]) {
    for (int j = 0; j < PRT_QUADS; ++j) {
        vec4 r = uLight[j], g = uLight[PRT_QUADS + j], b = uLight[2 * PRT_QUADS + j];
        int k = 4 * j;
        light[k] = vec3(r.x, g.x, b.x);
        if (k + 1 < PRT_N2) {
            light[k + 1] = vec3(r.y, g.y, b.y);
        }
        if (k + 2 < PRT_N2) {
            light[k + 2] = vec3(r.z, g.z, b.z);
        }
        if (k + 3 < PRT_N2) {
            light[k + 3] = vec3(r.w, g.w, b.w);
        }
    }
}

#endif
#endif
