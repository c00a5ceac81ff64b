// Diffuse PRT per pixel from transfer textures (Sloan, Kautz & Snyder 2002,
// eq. 2, evaluated per texel instead of per vertex; prtTransferDot of prtkit.glsl):
//
//     B[c] = sum_k T(uv)[c', k] L[k, c]     c' = c (3-channel), 0 (1-channel)
//
// Needs from the loader: PRT_CHANNELS (1 or 3) and PRT_QUADS = ceil(order^2 / 4).
//
// uTransfer: a 2D texture array of PRT_CHANNELS * PRT_QUADS layers, RGBA16F
// (the .glb's half floats), LINEAR filtering, CLAMP_TO_EDGE; layer
// c * PRT_QUADS + j holds T[c, 4j .. 4j+3] (zero padded past order^2).
// Filtering the transfer and then taking the dot product equals filtering the
// radiance (both are linear), so this is the bilinear lightmap of T . L.
// The gutters are dilated at bake time, so no tap reads an empty texel.
//
// uLight[c * PRT_QUADS + j] = (L[4j .. 4j+3, c]): the layout of prt_diffuse.vert.

#include "prtkit.glsl"
#include "prt_fetch.glsl"
#include "tonemap.glsl"

uniform highp sampler2DArray uTransfer;
uniform float uExposureScale;
uniform int uOutputLinear;

in vec2 vUV;
layout(location = 0) out vec4 fragColor;

void main() {
    vec4 t[PRT_CHANNELS * PRT_QUADS];
    for (int j = 0; j < PRT_CHANNELS * PRT_QUADS; ++j) {
        t[j] = texture(uTransfer, vec3(vUV, float(j)));
    }
    fragColor = vec4(prtToneMap(prtTransferDot(t, uLight), uExposureScale, uOutputLinear), 1.0);
}
