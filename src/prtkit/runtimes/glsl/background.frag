// The environment behind the mesh: each pixel looks up the equirect map along
// its camera ray, turned into the map's frame.
//
// The ray is the far-plane point of the pixel, unprojected with the inverse
// view-projection, minus the eye.  Rotating the light by R moves a feature at
// d to R d (docs/conventions.md), so the pixel looking along w sees the map
// at R^T w: uEnvFromWorld = R^T keeps background and SH light turned alike.

#include "equirect.glsl"
#include "tonemap.glsl"

uniform sampler2D uEnv;
uniform mat4 uInvViewProj;
uniform vec3 uEye;
uniform mat3 uEnvFromWorld;
uniform float uExposureScale;
uniform int uOutputLinear;

in vec2 vNdc;
layout(location = 0) out vec4 fragColor;

void main() {
    vec4 p = uInvViewProj * vec4(vNdc, 1.0, 1.0);
    vec3 dir = normalize(p.xyz / p.w - uEye);
    vec3 radiance = prtSampleEquirect(uEnv, uEnvFromWorld * dir);
    fragColor = vec4(prtToneMap(radiance, uExposureScale, uOutputLinear), 1.0);
}
