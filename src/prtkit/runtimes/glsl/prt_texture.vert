// Texture-space PRT (lightmap style): the vertex shader only passes the
// atlas UV on; the dot product runs per pixel in prt_texture.frag.
//
// aUV: TEXCOORD_0 in glTF's convention (u right, v down from the image's
// first row), which is also GL's: texture row 0 is uploaded first, at v = 0.

uniform mat4 uViewProj;

in vec3 aPosition;
in vec2 aUV;
out vec2 vUV;

void main() {
    vUV = aUV;
    gl_Position = uViewProj * vec4(aPosition, 1.0);
}
