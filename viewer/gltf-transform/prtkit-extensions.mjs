// prtkit's glTF vendor extensions for glTF-Transform (@gltf-transform/core 4.x), so that its CLI and
// scripts keep a bake's data through copy, prune, dedup, weld, draco, meshopt, quantize, reorder, ...
// (docs/engine-exports.md, "glTF-Transform"; the layouts: docs/format-bake.md):
//
// * PRTKIT_wavelet_transfer (on a mesh primitive): a wavelet bake's sparse transfer, four accessors
//   (indptr, rows, values, step) and plain numbers (cubeSize, bits, channels, vertices, nnz,
//   vertexAttribute).  The rows are numbered by the vertex attribute `_prtkit_vertex` (each vertex's
//   number as prtkit wrote it), which the tools carry like any attribute: prtkit maps the rows back.
// * PRTKIT_wavelet_glossy (on a mesh primitive, beside PRTKIT_wavelet_transfer): a glossy wavelet bake's
//   factored BRDF, accessors (brdfView, brdfLight: the tables g_k and h_k; frameNormals) and plain JSON
//   (rowsPerVertex, diffuseRow, brdfTerms, brdfResolution, diffuse, specular, brdfSigma), kept verbatim.
// * PRTKIT_texture_transfer (on a material): {"textures": [textureInfo, ...], ...}: the textures are
//   kept as textures of the material (prune keeps them and the TEXCOORD_n they use; dedup and resize may
//   merge or rewrite them), each textureInfo's other keys and every other key are kept verbatim.
// * PRTKIT_probe_transfer (on the root): a probe grid's per-probe arrays as accessors (positions,
//   requested, valid, moved, backFraction, meanDistance, transfer, depth; docs/probes.md, "Files"), kept
//   as the root's (prune keeps them, no tool treats them as vertex data), every other key verbatim.
//
// Use: gltf-transform <command> in.glb out.glb --config viewer/gltf-transform/gltf-transform.config.mjs
// or, in a script: new NodeIO().registerExtensions([...ALL_EXTENSIONS, ...PRTKIT_EXTENSIONS]).
import { Extension, ExtensionProperty, PropertyType, RefMap, TextureChannel, TextureInfo } from "@gltf-transform/core";

export const PRTKIT_WAVELET_TRANSFER = "PRTKIT_wavelet_transfer";
export const PRTKIT_TEXTURE_TRANSFER = "PRTKIT_texture_transfer";
export const PRTKIT_WAVELET_GLOSSY = "PRTKIT_wavelet_glossy";
export const PRTKIT_PROBE_TRANSFER = "PRTKIT_probe_transfer";

/**
 * The property class of a vendor extension whose keys are accessor indices (`arrays`, a RefMap: the accessors
 * stay referenced, so prune keeps them, and carry `usage` on their edges) and plain JSON (every other key,
 * kept verbatim).
 * @param {string} name the extension's name
 * @param {string} propertyType the property's type name in glTF-Transform's graph
 * @param {string} parentType what it hangs on (PropertyType.PRIMITIVE, PropertyType.ROOT)
 * @param {string} usage the accessors' usage group: buffer views of their own, no target (not vertex data)
 */
function arrayProperty(name, propertyType, parentType, usage) {
  return class Property extends ExtensionProperty {
    static EXTENSION_NAME = name;

    init() {
      this.extensionName = name;
      this.propertyType = propertyType;
      this.parentTypes = [parentType];
    }

    getDefaults() {
      return Object.assign(super.getDefaults(), { arrays: new RefMap(), fields: {} });
    }

    /** @param {string} key @returns {import("@gltf-transform/core").Accessor | null} */
    getArray(key) {
      return this.getRefMap("arrays", key);
    }

    /** @param {string} key @param {import("@gltf-transform/core").Accessor | null} accessor */
    setArray(key, accessor) {
      return this.setRefMap("arrays", key, accessor, { usage });
    }

    listArrayNames() {
      return this.listRefMapKeys("arrays");
    }

    /** The extension's keys other than the accessors (plain JSON). */
    getFields() {
      return clone(this.get("fields"));
    }

    /** @param {Record<string, unknown>} fields */
    setFields(fields) {
      return this.set("fields", clone(fields));
    }
  };
}

/**
 * An extension property of `arrayProperty` from its JSON `def`: each key of `arrays` holding the index of an
 * existing accessor becomes that accessor, every other key (a bad index included: prtkit refuses it) a field.
 * @param {InstanceType<ReturnType<typeof arrayProperty>>} ext
 * @param {Record<string, unknown>} def
 * @param {string[]} arrays
 * @param {import("@gltf-transform/core").ReaderContext} context
 */
function readArrays(ext, def, arrays, context) {
  /** @type {Record<string, unknown>} */
  const fields = {};
  for (const [key, value] of Object.entries(def)) {
    const accessor = arrays.includes(key) && Number.isInteger(value) ? context.accessors[/** @type {number} */ (value)] : undefined;
    if (accessor) ext.setArray(key, accessor);
    else fields[key] = value;
  }
  return ext.setFields(fields);
}

/**
 * The JSON of an `arrayProperty`: its fields, then each accessor of `arrays` by its index in the written file.
 * @param {InstanceType<ReturnType<typeof arrayProperty>>} ext
 * @param {string[]} arrays
 * @param {import("@gltf-transform/core").WriterContext} context
 */
function writeArrays(ext, arrays, context) {
  const def = ext.getFields();
  for (const key of arrays) {
    const accessor = ext.getArray(key);
    if (accessor) def[key] = context.accessorIndexMap.get(accessor);
  }
  return def;
}

/**
 * Put an `arrayProperty`'s accessors in their usage group before the writer groups the rest.
 * @param {Iterable<InstanceType<ReturnType<typeof arrayProperty>>>} exts
 * @param {string} usage
 * @param {import("@gltf-transform/core").WriterContext} context
 */
function groupArrays(exts, usage, context) {
  for (const ext of exts) {
    for (const key of ext.listArrayNames()) {
      const accessor = ext.getArray(key);
      if (accessor) context.addAccessorToUsageGroup(accessor, usage);
    }
  }
}

/**
 * A vendor extension on a mesh primitive whose keys are accessor indices (`arrays`, kept with the primitive:
 * prune keeps them, dedup may share them) and plain JSON (every other key, kept verbatim).  Returns the
 * property class (one per primitive) and the Extension class.
 * @param {string} name the extension's name
 * @param {string} propertyType the property's type name in glTF-Transform's graph
 * @param {string[]} arrays the keys holding accessor indices, in the order they are written
 * @param {string} usage the accessors' usage group: buffer views of their own, no target (not vertex data)
 */
function primitiveExtension(name, propertyType, arrays, usage) {
  const Property = arrayProperty(name, propertyType, PropertyType.PRIMITIVE, usage);

  class PrimitiveExtension extends Extension {
    static EXTENSION_NAME = name;
    extensionName = name;
    prewriteTypes = [PropertyType.ACCESSOR];

    create() {
      return new Property(this.document.getGraph());
    }

    /** @param {import("@gltf-transform/core").ReaderContext} context */
    read(context) {
      const meshDefs = context.jsonDoc.json.meshes || [];
      meshDefs.forEach((meshDef, meshIndex) => {
        const prims = context.meshes[meshIndex].listPrimitives();
        (meshDef.primitives || []).forEach((primDef, primIndex) => {
          const def = primDef.extensions?.[name];
          if (!def || typeof def !== "object") return;
          const ext = readArrays(this.create(), /** @type {Record<string, unknown>} */ (def), arrays, context);
          prims[primIndex].setExtension(name, ext);
        });
      });
      return this;
    }

    /** @param {import("@gltf-transform/core").WriterContext} context */
    prewrite(context) {
      groupArrays(/** @type {Set<InstanceType<typeof Property>>} */ (this.properties), usage, context);
      return this;
    }

    /** @param {import("@gltf-transform/core").WriterContext} context */
    write(context) {
      const json = context.jsonDoc.json;
      for (const mesh of this.document.getRoot().listMeshes()) {
        const meshIndex = context.meshIndexMap.get(mesh);
        if (meshIndex === undefined) continue;
        mesh.listPrimitives().forEach((prim, primIndex) => {
          const ext = prim.getExtension(name);
          if (!ext) return;
          const def = writeArrays(/** @type {InstanceType<typeof Property>} */ (ext), arrays, context);
          const primDef = json.meshes[meshIndex].primitives[primIndex];
          primDef.extensions = primDef.extensions || {};
          primDef.extensions[name] = def;
        });
      }
      return this;
    }
  }

  return { Property, PrimitiveExtension };
}

const clone = (/** @type {unknown} */ x) => (x === undefined ? undefined : JSON.parse(JSON.stringify(x)));

const wavelet = primitiveExtension(PRTKIT_WAVELET_TRANSFER, "PrtkitWaveletTransfer", ["indptr", "rows", "values", "step"],
  "PRTKIT_WAVELET_TRANSFER");
/** The extension object of a primitive: the transfer's accessors (a map) and its other keys verbatim. */
export const WaveletTransfer = wavelet.Property;
/** PRTKIT_wavelet_transfer for glTF-Transform: read, keep and write a wavelet bake's transfer. */
export class PrtkitWaveletTransfer extends wavelet.PrimitiveExtension {
  createWaveletTransfer() {
    return this.create();
  }
}

// frameNormals (optional: the normals the frames were built from, numbered like _prtkit_vertex) is an
// accessor too: kept verbatim, its number would point at whatever accessor a tool renumbered into its place.
const glossy = primitiveExtension(PRTKIT_WAVELET_GLOSSY, "PrtkitWaveletGlossy", ["brdfView", "brdfLight", "frameNormals"],
  "PRTKIT_WAVELET_GLOSSY");
/** The extension object of a glossy wavelet primitive: the BRDF tables' accessors and its other keys verbatim. */
export const WaveletGlossy = glossy.Property;
/** PRTKIT_wavelet_glossy for glTF-Transform: read, keep and write a glossy wavelet bake's factored BRDF. */
export class PrtkitWaveletGlossy extends glossy.PrimitiveExtension {
  createWaveletGlossy() {
    return this.create();
  }
}

const PROBE_ARRAYS = ["positions", "requested", "valid", "moved", "backFraction", "meanDistance", "transfer", "depth"];
/**
 * The extension object of the root: a probe grid's per-probe accessors (src/prtkit/kinds/probes/glb.py's
 * `_ARRAYS`, written in that order) and its other keys (format, version, counts, bounds, order, ..., meta)
 * verbatim.
 */
export const ProbeTransfer = arrayProperty(PRTKIT_PROBE_TRANSFER, "PrtkitProbeTransfer", PropertyType.ROOT,
  "PRTKIT_PROBE_TRANSFER");

/**
 * PRTKIT_probe_transfer for glTF-Transform: keep a probe grid's arrays, which hang on the document's root.
 * They are referenced by no mesh: prune, dedup, weld, reorder, quantize and Draco (all of which work on
 * primitives) leave them alone, meshopt compresses their buffer view losslessly (no filter: not vertex data).
 */
export class PrtkitProbeTransfer extends Extension {
  static EXTENSION_NAME = PRTKIT_PROBE_TRANSFER;
  extensionName = PRTKIT_PROBE_TRANSFER;
  prewriteTypes = [PropertyType.ACCESSOR];

  createProbeTransfer() {
    return new ProbeTransfer(this.document.getGraph());
  }

  /** @param {import("@gltf-transform/core").ReaderContext} context */
  read(context) {
    const def = context.jsonDoc.json.extensions?.[PRTKIT_PROBE_TRANSFER];
    if (!def || typeof def !== "object" || Array.isArray(def)) return this;
    const ext = readArrays(this.createProbeTransfer(), /** @type {Record<string, unknown>} */ (def), PROBE_ARRAYS, context);
    this.document.getRoot().setExtension(PRTKIT_PROBE_TRANSFER, ext);
    return this;
  }

  /** The root's property, or null (a detached one is not written). */
  rootProperty() {
    return /** @type {InstanceType<typeof ProbeTransfer> | null} */ (this.document.getRoot().getExtension(PRTKIT_PROBE_TRANSFER));
  }

  /** @param {import("@gltf-transform/core").WriterContext} context */
  prewrite(context) {
    const ext = this.rootProperty();
    if (ext) groupArrays([ext], "PRTKIT_PROBE_TRANSFER", context);
    return this;
  }

  /** @param {import("@gltf-transform/core").WriterContext} context */
  write(context) {
    const ext = this.rootProperty();
    if (!ext) return this;
    const json = context.jsonDoc.json;
    const def = writeArrays(ext, PROBE_ARRAYS, context);
    for (const key of PROBE_ARRAYS) if (Number.isInteger(def[key])) declarePaddedStride(json, def[key]);
    json.extensions = json.extensions || {};
    json.extensions[PRTKIT_PROBE_TRANSFER] = def;
    return this;
  }
}

const COMPONENT_BYTES = { 5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4 };
const COMPONENTS = { SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4, MAT2: 4, MAT3: 9, MAT4: 16 };

/**
 * EXT_meshopt_compression (ATTRIBUTES mode) pads every element to a multiple of 4 bytes (valid and moved:
 * one byte each, decoded as 4), but writes the padded stride into its own extension only, not into a view
 * that holds no vertex data: read as tightly packed, valid would be [v0, 0, 0, 0, v1, ...] with no error.
 * Declare it on the view (the extension's byteStride must then equal the view's: it does); meshopt groups
 * accessors by stride, so it holds for every accessor of the view, and readers that follow a view's
 * byteStride (prtkit's, glTF-Transform's own) read the padded elements.  A no-op without meshopt or for
 * 4-byte elements (the wavelet layouts use only those, src/prtkit/kinds/wavelet/glb_transfer.py).
 * @param {any} json the glTF JSON being written
 * @param {number} index an accessor's index
 */
function declarePaddedStride(json, index) {
  const a = json.accessors?.[index];
  const view = json.bufferViews?.[a?.bufferView];
  const stride = view?.extensions?.EXT_meshopt_compression?.byteStride;
  const size = COMPONENT_BYTES[/** @type {keyof typeof COMPONENT_BYTES} */ (a?.componentType)] *
    COMPONENTS[/** @type {keyof typeof COMPONENTS} */ (a?.type)];
  if (view && view.byteStride === undefined && Number.isInteger(stride) && size && stride !== size) view.byteStride = stride;
}

/** The extension object of a material: its textures (with their textureInfos) and its other keys verbatim. */
export class TextureTransfer extends ExtensionProperty {
  static EXTENSION_NAME = PRTKIT_TEXTURE_TRANSFER;

  init() {
    this.extensionName = PRTKIT_TEXTURE_TRANSFER;
    this.propertyType = "PrtkitTextureTransfer";
    this.parentTypes = [PropertyType.MATERIAL];
  }

  // Refs named `texture` and `textureInfo` (the `<slot>` / `<slot>Info` pairing glTF-Transform's
  // functions follow: prune keeps the TEXCOORD_n a textureInfo uses, listTextureInfo finds them), keyed
  // by the position in "textures" so that dedup may make two entries one texture.
  getDefaults() {
    return Object.assign(super.getDefaults(), {
      texture: new RefMap(),
      textureInfo: new RefMap(),
      entries: [],
      fields: {},
    });
  }

  /** How many entries "textures" has. */
  getCount() {
    return this.get("entries").length;
  }

  /** @param {number} i */
  getTexture(i) {
    return this.getRefMap("texture", String(i));
  }

  /** @param {number} i */
  getTextureInfo(i) {
    return this.getRefMap("textureInfo", String(i));
  }

  /** Entry i's textureInfo keys other than index, texCoord, extensions and extras (plain JSON). @param {number} i */
  getEntryFields(i) {
    return clone(this.get("entries")[i]);
  }

  /**
   * Append an entry: its texture, its textureInfo's other keys.
   * @param {import("@gltf-transform/core").Texture | null} texture
   * @param {Record<string, unknown>} fields
   * @returns {TextureInfo}
   */
  addEntry(texture, fields) {
    const i = this.getCount();
    const info = new TextureInfo(this.graph, "textureInfo");
    this.setRefMap("texture", String(i), texture, { channels: TextureChannel.R | TextureChannel.G | TextureChannel.B | TextureChannel.A });
    this.setRefMap("textureInfo", String(i), info);
    this.set("entries", [...this.get("entries"), clone(fields)]);
    return info;
  }

  getFields() {
    return clone(this.get("fields"));
  }

  /** @param {Record<string, unknown>} fields */
  setFields(fields) {
    return this.set("fields", clone(fields));
  }
}

/** Keys of a textureInfo that glTF-Transform's TextureInfo holds itself. */
const INFO_KEYS = new Set(["index", "texCoord", "extensions", "extras"]);

/** PRTKIT_texture_transfer for glTF-Transform: keep a texture bake's transfer textures on its material. */
export class PrtkitTextureTransfer extends Extension {
  static EXTENSION_NAME = PRTKIT_TEXTURE_TRANSFER;
  extensionName = PRTKIT_TEXTURE_TRANSFER;
  // As KHR_materials_* do: read once the textures exist, write before the images go into the buffer.
  prereadTypes = [PropertyType.MESH];
  prewriteTypes = [PropertyType.MESH];

  createTextureTransfer() {
    return new TextureTransfer(this.document.getGraph());
  }

  read() {
    return this;
  }

  write() {
    return this;
  }

  /** @param {import("@gltf-transform/core").ReaderContext} context */
  preread(context) {
    const json = context.jsonDoc.json;
    const textureDefs = json.textures || [];
    (json.materials || []).forEach((materialDef, materialIndex) => {
      const def = materialDef.extensions?.[PRTKIT_TEXTURE_TRANSFER];
      if (!def || typeof def !== "object") return;
      const ext = this.createTextureTransfer();
      const { textures, ...fields } = /** @type {Record<string, any>} */ (def);
      for (const infoDef of Array.isArray(textures) ? textures : []) {
        const source = textureDefs[infoDef?.index]?.source;
        const texture = Number.isInteger(source) ? context.textures[source] : null;
        /** @type {Record<string, unknown>} */
        const rest = {};
        for (const [k, v] of Object.entries(infoDef ?? {})) if (!INFO_KEYS.has(k)) rest[k] = v;
        const info = ext.addEntry(texture ?? null, rest);
        if (texture) context.setTextureInfo(info, infoDef);
      }
      ext.setFields(fields);
      context.materials[materialIndex].setExtension(PRTKIT_TEXTURE_TRANSFER, ext);
    });
    return this;
  }

  /** @param {import("@gltf-transform/core").WriterContext} context */
  prewrite(context) {
    const json = context.jsonDoc.json;
    for (const material of this.document.getRoot().listMaterials()) {
      const ext = material.getExtension(PRTKIT_TEXTURE_TRANSFER);
      if (!ext) continue;
      const t = /** @type {TextureTransfer} */ (ext);
      const materialIndex = context.materialIndexMap.get(material);
      if (materialIndex === undefined) continue;
      const textures = [];
      for (let i = 0; i < t.getCount(); i++) {
        const texture = t.getTexture(i);
        if (!texture) continue; // a texture the file never had: nothing to point at
        const info = t.getTextureInfo(i);
        // The very object createTextureInfoDef made: the textureInfo's own extensions (KHR_texture_transform)
        // are written into it later.  texCoord even when 0 (createTextureInfoDef leaves the default out).
        const def = context.createTextureInfoDef(texture, info);
        def.texCoord = info.getTexCoord();
        textures.push(Object.assign(def, t.getEntryFields(i)));
      }
      const materialDef = json.materials[materialIndex];
      materialDef.extensions = materialDef.extensions || {};
      materialDef.extensions[PRTKIT_TEXTURE_TRANSFER] = { ...t.getFields(), textures };
    }
    return this;
  }
}

/** prtkit's extensions, for NodeIO.registerExtensions and gltf-transform.config.mjs. */
export const PRTKIT_EXTENSIONS = [PrtkitWaveletTransfer, PrtkitWaveletGlossy, PrtkitTextureTransfer, PrtkitProbeTransfer];
