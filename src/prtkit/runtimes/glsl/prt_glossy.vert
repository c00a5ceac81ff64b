// Glossy PRT in the vertex shader (Sloan, Kautz & Snyder 2002, section 6; docs/glossy.md):
//
//     Lin[c] = M[v, c'] L[:, c]                        transferred incident radiance (SH, global frame)
//     B[c]   = D[c] sum_k (A_l / pi) Lin[c]_k y_k(n)   diffuse
//            + S[c] sum_k  a_l       Lin[c]_k y_k(R)   glossy, R = reflect(-v, n), v toward uEye
//
// c' = c for 3-channel matrices, 0 for 1-channel.  Needs PRT_CHANNELS (1|3),
// PRT_QUADS = ceil(order^2 / 4) and PRT_ORDER.
//
// Transfer texture uTransfer (RGBA32F, uTexWidth texels wide, read row-major by
// index): vertex v owns PRT_CHANNELS * order^2 * PRT_QUADS texels from
// v * PRT_CHANNELS * order^2 * PRT_QUADS; texel (c * order^2 + i) * PRT_QUADS + j
// holds M[v, c, i, 4j .. 4j+3] (row i of the matrix, zero padded past order^2).
// uLight is packed as for prt_diffuse.vert.  uDiffuseFactors = A_l / pi and
// uLobeFactors = a_l (the lobe's Funk-Hecke factors, a_0 = 1), per band.
// Output vRadiance feeds prt.frag unchanged.

#include "sh_basis.glsl"

#define PRT_N2 (PRT_ORDER * PRT_ORDER)

uniform mat4 uViewProj;
uniform highp sampler2D uTransfer;
uniform int uTexWidth;
uniform vec4 uLight[3 * PRT_QUADS];
uniform vec3 uEye;
uniform float uDiffuseFactors[PRT_ORDER];
uniform float uLobeFactors[PRT_ORDER];
uniform vec3 uDiffuse;
uniform vec3 uSpecular;

in vec3 aPosition;
in vec3 aNormal;
out vec3 vRadiance;

vec4 prtMatrixTexel(int t) {
    return texelFetch(uTransfer, ivec2(t % uTexWidth, t / uTexWidth), 0);
}

void main() {
    vec3 n = normalize(aNormal);
    vec3 v = normalize(uEye - aPosition);
    vec3 r = normalize(2.0 * dot(n, v) * n - v);
    float yn[PRT_N2];
    float yr[PRT_N2];
    prtEvalSH(n, yn);
    prtEvalSH(r, yr);
    int base = gl_VertexID * (PRT_CHANNELS * PRT_N2 * PRT_QUADS);
    vec3 dif = vec3(0.0), spec = vec3(0.0);
    for (int l = 0; l < PRT_ORDER; ++l) {
        for (int i = l * l; i < (l + 1) * (l + 1); ++i) {
            vec3 lin = vec3(0.0);  // (M L)_i per colour
            for (int j = 0; j < PRT_QUADS; ++j) {
#if PRT_CHANNELS == 1
                vec4 t = prtMatrixTexel(base + i * PRT_QUADS + j);
                lin += vec3(dot(t, uLight[j]), dot(t, uLight[PRT_QUADS + j]), dot(t, uLight[2 * PRT_QUADS + j]));
#else
                lin.r += dot(prtMatrixTexel(base + i * PRT_QUADS + j), uLight[j]);
                lin.g += dot(prtMatrixTexel(base + (PRT_N2 + i) * PRT_QUADS + j), uLight[PRT_QUADS + j]);
                lin.b += dot(prtMatrixTexel(base + (2 * PRT_N2 + i) * PRT_QUADS + j), uLight[2 * PRT_QUADS + j]);
#endif
            }
            dif += (uDiffuseFactors[l] * yn[i]) * lin;
            spec += (uLobeFactors[l] * yr[i]) * lin;
        }
    }
    vRadiance = uDiffuse * dif + uSpecular * spec;
    gl_Position = uViewProj * vec4(aPosition, 1.0);
}
