// Local, deformable PRT in the vertex shader (Sloan, Luna & Snyder 2005, eq. 6):
// skin the normal and tangent, build the vertex's frame F = (T, N, T x N) (prtLdprtFrame),
// turn each zonal lobe's local axis a_i to F a_i, evaluate Y_lm there (O(order^2) per lobe)
// and dot with the light (prtLdprtLobe; both in prtkit.glsl):
//
//     B[c] = sum_i sum_l sqrt(4 pi / (2l+1)) z[i, c', l] sum_m Y_lm(F a_i) L[lm, c]
//
// with c' = c for 3-channel lobes and 0 for 1-channel ones.  The CPU twin is
// prtkit.relight.ldprt.relight_ldprt (frames from prtkit.geometry.tangents).
//
// Needs PRT_ORDER (1..8), PRT_QUADS = ceil(order^2 / 4), PRT_CHANNELS (1 or 3),
// LDPRT_LOBES (1..4), LDPRT_CHUNKS = ceil(order / 4), LDPRT_JOINTS (>= 1).
//
// Lobe texture uLobes (RGBA32F, uTexWidth texels wide, row-major by index):
// vertex v owns LDPRT_TEXELS = LDPRT_LOBES * (1 + PRT_CHANNELS * LDPRT_CHUNKS)
// texels from v * LDPRT_TEXELS: first the LDPRT_LOBES local axes (xyz), then for
// lobe i and channel c the texels (i * PRT_CHANNELS + c) * LDPRT_CHUNKS + j holding
// z_l for l = 4j .. 4j+3 (zero past the order).
//
// Linear blend skinning: uJoints[j] = world(joint j, t) * inverse bind matrix;
// aJoints / aWeights are glTF's JOINTS_0 / WEIGHTS_0 (a static mesh: joint 0 = identity, weight 1).
// Normals and tangents use the blended 3x3 (rigid joints).

#include "prtkit.glsl"
#include "prt_fetch.glsl"

#define LDPRT_TEXELS (LDPRT_LOBES * (1 + PRT_CHANNELS * LDPRT_CHUNKS))

uniform mat4 uViewProj;
uniform mat4 uJoints[LDPRT_JOINTS];
uniform highp sampler2D uLobes;
uniform int uTexWidth;

in vec3 aPosition;
in vec3 aNormal;
in vec4 aTangent;
in vec4 aJoints;
in vec4 aWeights;
out vec3 vRadiance;

void main() {
    mat4 skin = aWeights.x * uJoints[int(aJoints.x)] + aWeights.y * uJoints[int(aJoints.y)]
              + aWeights.z * uJoints[int(aJoints.z)] + aWeights.w * uJoints[int(aJoints.w)];
    vec3 pos = (skin * vec4(aPosition, 1.0)).xyz;
    mat3 frame = prtLdprtFrame(mat3(skin) * aNormal, mat3(skin) * aTangent.xyz);
    vec3 light[PRT_N2];
    prtUniformLight(light);
    int base = gl_VertexID * LDPRT_TEXELS;
    vec3 radiance = vec3(0.0);
    float z[PRT_CHANNELS * PRT_ORDER];
    for (int i = 0; i < LDPRT_LOBES; ++i) {
        for (int c = 0; c < PRT_CHANNELS; ++c) {
            for (int l = 0; l < PRT_ORDER; ++l) {
                z[c * PRT_ORDER + l] = prtTexelValue(uLobes, uTexWidth, base + LDPRT_LOBES + (i * PRT_CHANNELS + c) * LDPRT_CHUNKS, l);
            }
        }
        radiance += prtLdprtLobe(frame * prtTexel(uLobes, uTexWidth, base + i).xyz, z, light);
    }
    vRadiance = radiance;
    gl_Position = uViewProj * vec4(pos, 1.0);
}
