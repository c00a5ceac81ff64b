// Diffuse PRT straight from clustered-PCA data in the vertex shader
// (Sloan, Hall, Hart & Snyder 2003, eq. 4):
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

uniform mat4 uViewProj;
uniform highp sampler2D uVertexData;
uniform highp sampler2D uClusterLight;
uniform int uTexWidth;
uniform int uClusterTexWidth;

in vec3 aPosition;
out vec3 vRadiance;

float prtVertexValue(int base, int i) {
    int t = base + i / 4;
    vec4 q = texelFetch(uVertexData, ivec2(t % uTexWidth, t / uTexWidth), 0);
    int c = i - 4 * (i / 4);
    return c == 0 ? q.x : (c == 1 ? q.y : (c == 2 ? q.z : q.w));
}

vec3 prtClusterLight(int t) {
    return texelFetch(uClusterLight, ivec2(t % uClusterTexWidth, t / uClusterTexWidth), 0).rgb;
}

void main() {
    int base = gl_VertexID * PRT_VQUADS;
    int k = int(prtVertexValue(base, 0) + 0.5);
    int cbase = k * (PRT_PCA + 1);
    vec3 b = prtClusterLight(cbase);
    for (int j = 0; j < PRT_PCA; ++j) {
        b += prtVertexValue(base, j + 1) * prtClusterLight(cbase + 1 + j);
    }
    vRadiance = b;
    gl_Position = uViewProj * vec4(aPosition, 1.0);
}
