// Diffuse PRT straight from clustered-PCA data in the vertex shader
// (Sloan, Hall, Hart & Snyder 2003, eq. 4), prtCpcaDecode of prtkit.glsl:
//
//     B = (m_k . L) + sum_{j < PRT_PCA} w_j (e_kj . L)
//
// The per-cluster products (m_k . L) and (e_kj . L) are computed on the CPU
// once per frame, K * (PRT_PCA + 1) of them; each vertex then does PRT_PCA
// multiply-adds per colour.
//
// Needs from the loader: PRT_PCA (M >= 0) and PRT_VQUADS = ceil((M + 1) / 4).
//
// uVertexData (RGBA32F, uTexWidth texels wide, row-major by index): vertex v owns
// PRT_VQUADS texels from v * PRT_VQUADS: the floats (cluster k, w_0, ..., w_{M-1}),
// zero padded.  uClusterLight (RGBA32F, uClusterTexWidth wide): cluster k owns
// PRT_PCA + 1 texels from k * (PRT_PCA + 1): (m_k . L) then (e_kj . L), RGB in .rgb,
// with any quantisation scale of the weights already folded in.

#include "prtkit.glsl"
#include "prt_fetch.glsl"

uniform mat4 uViewProj;
uniform highp sampler2D uVertexData;
uniform highp sampler2D uClusterLight;
uniform int uTexWidth;
uniform int uClusterTexWidth;

in vec3 aPosition;
out vec3 vRadiance;

void main() {
    int base = gl_VertexID * PRT_VQUADS;
    int k = int(prtTexelValue(uVertexData, uTexWidth, base, 0) + 0.5);
    int cbase = k * (PRT_PCA + 1);
    float w[PRT_PCA_SLOTS];
    vec3 e[PRT_PCA_SLOTS];
    w[0] = 0.0;
    e[0] = vec3(0.0);
    for (int j = 0; j < PRT_PCA; ++j) {
        w[j] = prtTexelValue(uVertexData, uTexWidth, base, j + 1);
        e[j] = prtTexel(uClusterLight, uClusterTexWidth, cbase + 1 + j).rgb;
    }
    vRadiance = prtCpcaDecode(prtTexel(uClusterLight, uClusterTexWidth, cbase).rgb, w, e);
    gl_Position = uViewProj * vec4(aPosition, 1.0);
}
