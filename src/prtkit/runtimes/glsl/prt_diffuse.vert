// Diffuse PRT in the vertex shader: the seed's per-vertex dot product
// (Sloan, Kautz & Snyder 2002, eq. 2)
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
// way: each texel of transfer meets its light with one dot().
//
// Indexed by gl_VertexID rather than attributes because order 10 x 3 channels
// is 300 floats a vertex, far past the 16 vec4 attributes GL guarantees.

uniform mat4 uViewProj;
uniform highp sampler2D uTransfer;
uniform int uTexWidth;
uniform vec4 uLight[3 * PRT_QUADS];

in vec3 aPosition;
out vec3 vRadiance;

vec4 prtTransferTexel(int t) {
    return texelFetch(uTransfer, ivec2(t % uTexWidth, t / uTexWidth), 0);
}

void main() {
    int base = gl_VertexID * (PRT_CHANNELS * PRT_QUADS);
    vec3 b = vec3(0.0);
    for (int j = 0; j < PRT_QUADS; ++j) {
#if PRT_CHANNELS == 1
        vec4 t = prtTransferTexel(base + j);
        b += vec3(dot(t, uLight[j]), dot(t, uLight[PRT_QUADS + j]), dot(t, uLight[2 * PRT_QUADS + j]));
#else
        b.r += dot(prtTransferTexel(base + j), uLight[j]);
        b.g += dot(prtTransferTexel(base + PRT_QUADS + j), uLight[PRT_QUADS + j]);
        b.b += dot(prtTransferTexel(base + 2 * PRT_QUADS + j), uLight[2 * PRT_QUADS + j]);
#endif
    }
    vRadiance = b;
    gl_Position = uViewProj * vec4(aPosition, 1.0);
}
