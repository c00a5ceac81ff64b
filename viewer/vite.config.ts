// Vite build of the prtkit web viewer: static files with relative URLs
// (base './') written into the Python package, src/prtkit/data/viewer/, where
// `prtkit view` finds them as package data and can serve them from any path.
// That folder is build output (gitignored), emptied on each build.  The GLSL
// is imported with ?raw from the Python package's shader folder (alias
// @prtkit-shaders), the same files `prtkit render` compiles.
import { fileURLToPath } from "node:url";
import { defineConfig } from "vite";

const shaders = fileURLToPath(new URL("../src/prtkit/runtimes/glsl", import.meta.url));
// The shared arithmetic lives in the engine runtime's prtkit.glsl (one GLSL copy): dev serving must reach it.
const engine = fileURLToPath(new URL("../src/prtkit/runtimes/engine", import.meta.url));
const outDir = fileURLToPath(new URL("../src/prtkit/data/viewer", import.meta.url));

export default defineConfig({
  base: "./",
  resolve: { alias: { "@prtkit-shaders": shaders } },
  server: { fs: { allow: [".", shaders, engine] } },
  build: {
    outDir,
    emptyOutDir: true,
    target: "es2022",
    chunkSizeWarningLimit: 1500,
  },
});
