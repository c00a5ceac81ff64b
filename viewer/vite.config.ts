// Vite build of the prtkit web viewer: static files in dist/ with relative
// URLs (base './'), so `prtkit view` (src/prtkit/viewer_server.py) can serve
// them from any path.  The GLSL is imported with ?raw from the Python
// package's shader folder (alias @prtkit-shaders), the same files
// `prtkit render` compiles.
import { defineConfig } from "vite";
import { fileURLToPath } from "node:url";

const shaders = fileURLToPath(new URL("../src/prtkit/shaders", import.meta.url));

export default defineConfig({
  base: "./",
  resolve: { alias: { "@prtkit-shaders": shaders } },
  server: { fs: { allow: [".", shaders] } },
  build: {
    outDir: "dist",
    emptyOutDir: true,
    target: "es2022",
    chunkSizeWarningLimit: 1500,
  },
});
