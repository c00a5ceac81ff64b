// The chunks of a binary glTF (.glb) as the kinds' readers and sniffers see them (kinds/index.ts asks
// the sniffers; kinds/wavelet/wavelet.js and kinds/dynamic/dynamic.js read the chunks).  Plain ES
// module, no DOM, so node tests import it with the readers.

/**
 * The JSON and BIN chunks of a .glb, or null when it is not one.
 * @param {ArrayBuffer} buf
 * @returns {{ json: any, bin: ArrayBuffer | null } | null}
 */
export function glbChunks(buf) {
  if (buf.byteLength < 20) return null;
  const dv = new DataView(buf);
  if (dv.getUint32(0, true) !== 0x46546c67) return null; // "glTF"
  const jsonLen = dv.getUint32(12, true);
  if (dv.getUint32(16, true) !== 0x4e4f534a || 20 + jsonLen > buf.byteLength) return null; // "JSON"
  let json;
  try {
    json = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 20, jsonLen)));
  } catch {
    return null;
  }
  const off = 20 + jsonLen;
  let bin = null;
  if (off + 8 <= buf.byteLength && dv.getUint32(off + 4, true) === 0x004e4942) {
    const len = Math.min(dv.getUint32(off, true), buf.byteLength - off - 8);
    bin = buf.slice(off + 8, off + 8 + len);
  }
  return { json, bin };
}
