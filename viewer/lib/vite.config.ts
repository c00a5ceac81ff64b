// Vite library build of viewer/lib (npm run build:lib): one ES module, prtkit-three.js, with three.js left
// external (the user's own copy; three/examples/jsm's GLTFLoader is bundled and imports it), written into the
// Python package beside the viewer, src/prtkit/data/viewer/lib/ (gitignored build output, package data).
// The GLSL comes from src/prtkit/runtimes/glsl through the alias the viewer uses (@prtkit-shaders).
import { fileURLToPath } from "node:url";
import { defineConfig } from "vite";

const shaders = fileURLToPath(new URL("../../src/prtkit/runtimes/glsl", import.meta.url));
const outDir = fileURLToPath(new URL("../../src/prtkit/data/viewer/lib", import.meta.url));

export default defineConfig({
  root: fileURLToPath(new URL("..", import.meta.url)),
  resolve: { alias: { "@prtkit-shaders": shaders } },
  publicDir: false,
  build: {
    outDir,
    emptyOutDir: true,
    target: "es2022",
    minify: false,
    lib: { entry: fileURLToPath(new URL("index.ts", import.meta.url)), formats: ["es"], fileName: () => "prtkit-three.js" },
    rollupOptions: { external: ["three"] },
  },
});
