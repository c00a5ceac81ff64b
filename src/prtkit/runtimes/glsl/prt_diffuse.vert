// Diffuse PRT in the vertex shader: the seed's per-vertex dot product
// (Sloan, Kautz & Snyder 2002, eq. 2), prtTransferDot of prtkit.glsl:
//
//     B[c] = sum_k T[v, c', k] L[k, c]     c' = c (3-channel), 0 (1-channel)
//
// Needs from the loader: PRT_CHANNELS (1 or 3) and PRT_QUADS = ceil(order^2 / 4).
//
// Transfer texture uTransfer (RGBA32F, uTexWidth texels wide): vertex v owns
// PRT_CHANNELS * PRT_QUADS consecutive texels starting at texel index
// v * PRT_CHANNELS * PRT_QUADS, read row-major (index t at (t % W, t / W)).
// Texel c * PRT_QUADS + j of a vertex holds T[v, c, 4j .. 4j+3], zero padded
// past order^2, so every channel starts on a texel boundary.
//
// Light uLight[c * PRT_QUADS + j] = (L[4j .. 4j+3, c]), zero padded the same
// way (prt_fetch.glsl): the packed forms prtTransferDot takes.
//
// Indexed by gl_VertexID rather than attributes because order 10 x 3 channels
// is 300 floats a vertex, far past the 16 vec4 attributes GL guarantees.

#include "prtkit.glsl"
#include "prt_fetch.glsl"

uniform mat4 uViewProj;
uniform highp sampler2D uTransfer;
uniform int uTexWidth;

in vec3 aPosition;
out vec3 vRadiance;

void main() {
    int base = gl_VertexID * (PRT_CHANNELS * PRT_QUADS);
    vec4 t[PRT_CHANNELS * PRT_QUADS];
    for (int j = 0; j < PRT_CHANNELS * PRT_QUADS; ++j) {
        t[j] = prtTexel(uTransfer, uTexWidth, base + j);
    }
    vRadiance = prtTransferDot(t, uLight);
    gl_Position = uViewProj * vec4(aPosition, 1.0);
}
