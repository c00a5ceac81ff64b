// glTF-Transform CLI config that adds prtkit's vendor extensions to the ones it knows
// (docs/engine-exports.md, "glTF-Transform"):
//
//   gltf-transform <command> in.glb out.glb --config viewer/gltf-transform/gltf-transform.config.mjs
//
// The CLI replaces its list of extensions with this one (cli/src/config.ts), so it starts from all of
// its own; the Draco and meshopt codecs are left to its defaults.
import { ALL_EXTENSIONS } from "@gltf-transform/extensions";
import { PRTKIT_EXTENSIONS } from "./prtkit-extensions.mjs";

export default { extensions: [...ALL_EXTENSIONS, ...PRTKIT_EXTENSIONS] };
