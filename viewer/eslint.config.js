// ESLint flat config of the viewer (npm run lint runs tsc --noEmit, then this):
// eslint's and typescript-eslint's recommended rules over the sources, the
// node tests and the configs; the browser's globals in src/, node's elsewhere
// (and both in e2e.mjs, whose page.evaluate callbacks run in the page).
import js from "@eslint/js";
import { defineConfig } from "eslint/config";
import globals from "globals";
import tseslint from "typescript-eslint";

export default defineConfig(
  { ignores: ["node_modules/", "dist/"] },
  js.configs.recommended,
  tseslint.configs.recommended,
  {
    files: ["src/**/*.{ts,js}"],
    languageOptions: { globals: globals.browser },
  },
  {
    files: ["tests/**/*.mjs", "*.config.{js,ts}"],
    languageOptions: { globals: globals.node },
  },
  {
    files: ["tests/e2e.mjs"],
    languageOptions: { globals: { ...globals.node, ...globals.browser } },
  },
  {
    rules: {
      "@typescript-eslint/no-unused-vars": ["error", { argsIgnorePattern: "^_" }],
    },
  },
);
