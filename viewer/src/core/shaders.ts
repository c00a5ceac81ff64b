// The GLSL shared with `prtkit render` (src/prtkit/runtimes/glsl), imported as text
// at build time, with the same #include resolution as
// prtkit.runtimes.gl.shaders.resolve_includes (each file at most once per program).
// The shading arithmetic (SH, T.L, CPCA, glossy, LDPRT) is included from the engine
// runtime's prtkit.glsl (src/prtkit/runtimes/engine), the one copy of it: its shared
// functions compile as GLSL ES 3.00; its storage-buffer layer is left out below 4.30.
//
// The files carry no #version line.  three.js writes "#version 300 es" itself
// for a RawShaderMaterial with glslVersion GLSL3 (followed by its two
// SHADER_TYPE/SHADER_NAME #defines), so shaderSource() prepends the rest of
// prtkit.runtimes.gl.shaders' "es300" head: the precision statements, then the
// #defines, then "#line 1".
import backgroundFrag from "@prtkit-shaders/background.frag?raw";
import backgroundVert from "@prtkit-shaders/background.vert?raw";
import equirectGlsl from "@prtkit-shaders/equirect.glsl?raw";
import prtFrag from "@prtkit-shaders/prt.frag?raw";
import prtFetchGlsl from "@prtkit-shaders/prt_fetch.glsl?raw";
import prtCpcaVert from "@prtkit-shaders/prt_cpca.vert?raw";
import prtDiffuseVert from "@prtkit-shaders/prt_diffuse.vert?raw";
import prtGlossyVert from "@prtkit-shaders/prt_glossy.vert?raw";
import prtLdprtVert from "@prtkit-shaders/prt_ldprt.vert?raw";
import prtTextureFrag from "@prtkit-shaders/prt_texture.frag?raw";
import prtTextureVert from "@prtkit-shaders/prt_texture.vert?raw";
import tonemapGlsl from "@prtkit-shaders/tonemap.glsl?raw";
import vertexColorVert from "@prtkit-shaders/vertex_color.vert?raw";
// The alias names runtimes/glsl; its sibling engine/ holds the engine runtime.
import prtkitGlsl from "@prtkit-shaders/../engine/prtkit.glsl?raw";

const FILES: Record<string, string> = {
  "background.frag": backgroundFrag,
  "background.vert": backgroundVert,
  "equirect.glsl": equirectGlsl,
  "prt.frag": prtFrag,
  "prt_fetch.glsl": prtFetchGlsl,
  "prt_cpca.vert": prtCpcaVert,
  "prt_diffuse.vert": prtDiffuseVert,
  "prt_glossy.vert": prtGlossyVert,
  "prt_ldprt.vert": prtLdprtVert,
  "prt_texture.frag": prtTextureFrag,
  "prt_texture.vert": prtTextureVert,
  "tonemap.glsl": tonemapGlsl,
  "vertex_color.vert": vertexColorVert,
  "prtkit.glsl": prtkitGlsl,
};

export const ES300_PRECISION = "precision highp float;\nprecision highp int;\nprecision highp sampler2D;\n";

const INCLUDE = /^[ \t]*#include[ \t]+"([^"]+)"[ \t]*$/gm;

function shaderFile(name: string): string {
  const text = FILES[name];
  if (text === undefined) throw new Error(`shader ${JSON.stringify(name)} is missing from prtkit/runtimes/glsl and prtkit/runtimes/engine`);
  return text;
}

/** Text of shader file `name` with each #include "f.glsl" replaced by that file, recursively, once per program. */
export function resolveIncludes(name: string, seenIn: string[] = []): string {
  if (seenIn.includes(name)) return "";
  let seen = [...seenIn, name];
  return shaderFile(name).replace(INCLUDE, (_m, inc: string) => {
    if (seen.includes(inc)) return `// (already included: ${inc})`;
    const text = resolveIncludes(inc, seen);
    seen = [...seen, inc];
    return `// begin ${inc}\n${text}\n// end ${inc}`;
  });
}

/** GLSL ES 3.00 body of `name` (three.js adds the #version line): precision, #defines, includes resolved. */
export function shaderSource(name: string, defines: Record<string, number | string> = {}): string {
  const head = ES300_PRECISION + Object.entries(defines).map(([k, v]) => `#define ${k} ${v}\n`).join("");
  return head + "#line 1\n" + resolveIncludes(name);
}
