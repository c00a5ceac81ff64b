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
//
// Use: gltf-transform <command> in.glb out.glb --config viewer/gltf-transform/gltf-transform.config.mjs
// or, in a script: new NodeIO().registerExtensions([...ALL_EXTENSIONS, ...PRTKIT_EXTENSIONS]).
import { Extension, ExtensionProperty, PropertyType, RefMap, TextureChannel, TextureInfo } from "@gltf-transform/core";

export const PRTKIT_WAVELET_TRANSFER = "PRTKIT_wavelet_transfer";
export const PRTKIT_TEXTURE_TRANSFER = "PRTKIT_texture_transfer";
export const PRTKIT_WAVELET_GLOSSY = "PRTKIT_wavelet_glossy";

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
  class Property extends ExtensionProperty {
    static EXTENSION_NAME = name;

    init() {
      this.extensionName = name;
      this.propertyType = propertyType;
      this.parentTypes = [PropertyType.PRIMITIVE];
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
  }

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
          const ext = this.create();
          /** @type {Record<string, unknown>} */
          const fields = {};
          for (const [key, value] of Object.entries(def)) {
            const accessor = arrays.includes(key) && Number.isInteger(value) ? context.accessors[/** @type {number} */ (value)] : undefined;
            if (accessor) ext.setArray(key, accessor);
            else fields[key] = value;
          }
          ext.setFields(fields);
          prims[primIndex].setExtension(name, ext);
        });
      });
      return this;
    }

    /** @param {import("@gltf-transform/core").WriterContext} context */
    prewrite(context) {
      for (const prop of this.properties) {
        const ext = /** @type {Property} */ (prop);
        for (const key of ext.listArrayNames()) {
          const accessor = ext.getArray(key);
          if (accessor) context.addAccessorToUsageGroup(accessor, usage);
        }
      }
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
          const t = /** @type {Property} */ (ext);
          const def = t.getFields();
          for (const key of arrays) {
            const accessor = t.getArray(key);
            if (accessor) def[key] = context.accessorIndexMap.get(accessor);
          }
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
export const PRTKIT_EXTENSIONS = [PrtkitWaveletTransfer, PrtkitWaveletGlossy, PrtkitTextureTransfer];
