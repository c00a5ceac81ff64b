// Glossy PRT in the vertex shader (Sloan, Kautz & Snyder 2002, section 6; docs/glossy.md):
//
//     Lin[c] = M[v, c'] L[:, c]                        transferred incident radiance (SH, global frame)
//     B[c]   = D[c] sum_k (A_l / pi) Lin[c]_k y_k(n)   diffuse
//            + S[c] sum_k  a_l       Lin[c]_k y_k(R)   glossy, R = reflect(-v, n), v toward uEye
//
// Lin row by row with prtTransferDot, B with prtGlossyShade (prtkit.glsl).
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

#include "prtkit.glsl"
#include "prt_fetch.glsl"

uniform mat4 uViewProj;
uniform highp sampler2D uTransfer;
uniform int uTexWidth;
uniform vec3 uEye;
uniform float uDiffuseFactors[PRT_ORDER];
uniform float uLobeFactors[PRT_ORDER];
uniform vec3 uDiffuse;
uniform vec3 uSpecular;

in vec3 aPosition;
in vec3 aNormal;
out vec3 vRadiance;

void main() {
    int base = gl_VertexID * (PRT_CHANNELS * PRT_N2 * PRT_QUADS);
    vec4 row[PRT_CHANNELS * PRT_QUADS];
    vec3 lin[PRT_N2];
    for (int i = 0; i < PRT_N2; ++i) {
        for (int c = 0; c < PRT_CHANNELS; ++c) {
            for (int j = 0; j < PRT_QUADS; ++j) {
                row[c * PRT_QUADS + j] = prtTexel(uTransfer, uTexWidth, base + (c * PRT_N2 + i) * PRT_QUADS + j);
            }
        }
        lin[i] = prtTransferDot(row, uLight);
    }
    vRadiance = prtGlossyShade(lin, aNormal, uEye - aPosition, uDiffuseFactors, uLobeFactors, uDiffuse, uSpecular);
    gl_Position = uViewProj * vec4(aPosition, 1.0);
}
