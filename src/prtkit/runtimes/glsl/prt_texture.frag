// Diffuse PRT per pixel from transfer textures (Sloan, Kautz & Snyder 2002,
// eq. 2, evaluated per texel instead of per vertex):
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

#include "tonemap.glsl"

uniform highp sampler2DArray uTransfer;
uniform vec4 uLight[3 * PRT_QUADS];
uniform float uExposureScale;
uniform int uOutputLinear;

in vec2 vUV;
layout(location = 0) out vec4 fragColor;

void main() {
    vec3 b = vec3(0.0);
    for (int j = 0; j < PRT_QUADS; ++j) {
#if PRT_CHANNELS == 1
        vec4 t = texture(uTransfer, vec3(vUV, float(j)));
        b += vec3(dot(t, uLight[j]), dot(t, uLight[PRT_QUADS + j]), dot(t, uLight[2 * PRT_QUADS + j]));
#else
        b.r += dot(texture(uTransfer, vec3(vUV, float(j))), uLight[j]);
        b.g += dot(texture(uTransfer, vec3(vUV, float(PRT_QUADS + j))), uLight[PRT_QUADS + j]);
        b.b += dot(texture(uTransfer, vec3(vUV, float(2 * PRT_QUADS + j))), uLight[2 * PRT_QUADS + j]);
#endif
    }
    fragColor = vec4(prtToneMap(b, uExposureScale, uOutputLinear), 1.0);
}
