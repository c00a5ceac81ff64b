// Exit radiance interpolated from the vertices, tone-mapped per pixel.
// Interpolating radiance (not display values) keeps the tone map a pure
// per-pixel function, so a pixel at a vertex equals that vertex's relit
// colour after the same tone map.

#include "tonemap.glsl"

uniform float uExposureScale;
uniform int uOutputLinear;

in vec3 vRadiance;
layout(location = 0) out vec4 fragColor;

void main() {
    fragColor = vec4(prtToneMap(vRadiance, uExposureScale, uOutputLinear), 1.0);
}
