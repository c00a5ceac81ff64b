// Per-vertex radiance computed on the CPU (a wavelet bake relit by the sparse
// product of Ng, Ramamoorthi & Hanrahan 2003), interpolated and tone-mapped by
// prt.frag exactly as the SH shaders' vRadiance.
//
// aColor: linear exit radiance (V, 3), rewritten every frame.

uniform mat4 uViewProj;

in vec3 aPosition;
in vec3 aColor;
out vec3 vRadiance;

void main() {
    vRadiance = aColor;
    gl_Position = uViewProj * vec4(aPosition, 1.0);
}
