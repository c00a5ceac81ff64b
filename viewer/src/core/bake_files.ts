// Bakes the user brings: any .glb prtkit writes, dropped on the page or picked with the panel's
// "open bake…".  The file is read and checked here first by its kind (kinds/index.ts, through the
// `check` core/app.ts passes: core imports no kind), so a file that is no bake, or a corrupt one,
// leaves the bake shown and only says so.  A good one is kept in this browser's IndexedDB and the page
// reloads with ?drop=ID: the new bake starts in a fresh page, so nothing of the old one (its workers,
// its animation loop, its listeners, its panel rows) can outlive it, whatever its kind
// (viewer/src/README.md, "Opening another bake").  The newest KEEP files stay stored, so reload and
// the back button keep working.
import { ViewerError } from "./errors.js";
import { $ } from "./ui";

const DB = "prtkit-viewer";
const STORE = "bakes";
/** How many dropped bakes stay stored (the newest; a reload or the back button finds them). */
export const KEEP = 3;

interface Stored {
  id: string;
  name: string;
  bytes: ArrayBuffer;
}

function openDb(): Promise<IDBDatabase> {
  return new Promise((resolve, reject) => {
    const req = indexedDB.open(DB, 1);
    req.onupgradeneeded = () => { req.result.createObjectStore(STORE, { keyPath: "id" }); };
    req.onsuccess = () => resolve(req.result);
    req.onerror = () => reject(req.error);
    req.onblocked = () => reject(new Error("the browser's storage is held by another tab"));
  });
}

/** Run `body` in one transaction of the store; resolves with what `body` returns once it committed. */
async function inStore<T>(mode: IDBTransactionMode, body: (s: IDBObjectStore) => IDBRequest<T> | void): Promise<T | undefined> {
  const db = await openDb();
  try {
    return await new Promise<T | undefined>((resolve, reject) => {
      const tx = db.transaction(STORE, mode);
      const req = body(tx.objectStore(STORE));
      tx.oncomplete = () => resolve(req ? req.result : undefined);
      tx.onerror = () => reject(tx.error);
      tx.onabort = () => reject(tx.error ?? new Error("the write was aborted (storage full?)"));
    });
  } finally {
    db.close();
  }
}

const why = (e: unknown) => (e instanceof Error ? e.message : String(e));

/** Keep `buf` (the file `name`) in this browser; returns its id.  Ids sort by time, so the oldest go first. */
export async function stashBake(name: string, buf: ArrayBuffer): Promise<string> {
  const id = `${String(Date.now()).padStart(15, "0")}-${Math.random().toString(36).slice(2, 10)}`;
  try {
    await inStore("readwrite", (s) => { s.put({ id, name, bytes: buf } satisfies Stored); });
    const keys = ((await inStore("readonly", (s) => s.getAllKeys())) ?? []).map(String).sort();
    const old = keys.slice(0, Math.max(0, keys.length - KEEP));
    if (old.length) await inStore("readwrite", (s) => { for (const k of old) s.delete(k); });
  } catch (e) {
    throw new ViewerError("Cannot open the bake", `${name}: this browser did not keep it for the page (${why(e)}); serve it with prtkit view ${name}`);
  }
  return id;
}

/** The bytes and name of the bake kept as `id` (ViewerError once it is gone). */
export async function loadStashedBake(id: string): Promise<{ buf: ArrayBuffer; name: string }> {
  let rec: Stored | undefined;
  try {
    rec = (await inStore("readonly", (s) => s.get(id))) as Stored | undefined;
  } catch (e) {
    throw new ViewerError("Cannot open the dropped bake", `drop=${id}: this browser's storage cannot be read (${why(e)})`);
  }
  if (!rec) throw new ViewerError("The dropped bake is gone", `drop=${id}: this browser keeps only the ${KEEP} newest dropped bakes; drop the file again`);
  return { buf: rec.bytes, name: rec.name };
}

/** URL parameters that belong to one bake (its transfer set, animation time, wavelet K): not carried to the next. */
const PER_BAKE = ["model", "drop", "set", "time", "play", "terms"];

/**
 * The page's URL for the kept bake `id`: this view's URL (core/page_tools.ts viewUrl: the light, its
 * rotation, the exposure, the camera) less what belongs to the old bake, and the camera's direction
 * without its distance (the new mesh is framed anew).  A page that never came up gives its own URL.
 */
export function urlForStashed(id: string): string {
  let search = location.search;
  try {
    if (window.prtkitTools && window.prtkit) search = new URL(window.prtkitTools.viewUrl()).search;
  } catch { /* a page that failed half-way: its URL as it is */ }
  const q = new URLSearchParams(search);
  for (const k of PER_BAKE) q.delete(k);
  q.set("drop", id);
  // A map dropped on this page ("drop:NAME") lives in this page only: the new one starts on the URL's light.
  const cam = q.get("camera")?.split(",");
  if (cam && cam.length === 3) q.set("camera", cam.slice(0, 2).join(","));
  return `${location.pathname}?${q.toString()}`;
}

/** A reader's error with the file's name in it (the kinds' readers do not all name it). */
function naming(e: unknown, name: string): ViewerError {
  const title = e instanceof ViewerError ? e.title : "Cannot open the bake";
  const message = why(e);
  return new ViewerError(title, `${title} ${message}`.includes(name) ? message : `${name}: ${message}`);
}

/**
 * Open the file `file` in place of the bake shown: read and checked by `check` (kinds/index.ts's
 * openFile: throws saying what is wrong), kept, then the page reloads on it.  On a failure it throws
 * (a ViewerError naming the file) and the page stays as it is.
 */
export async function openBakeFile(file: File, check: (buf: ArrayBuffer, name: string) => Promise<unknown>): Promise<void> {
  let buf: ArrayBuffer;
  try {
    buf = await file.arrayBuffer();
    await check(buf, file.name);
  } catch (e) {
    throw naming(e, file.name);
  }
  location.assign(urlForStashed(await stashBake(file.name, buf)));
}

/**
 * The panel's first row (created once): the bake shown ("NAME · KIND", or that there is none) and the
 * "open bake…" file input.  Returns the input.
 */
export function bakeRow(shown: string): HTMLInputElement {
  let input = document.getElementById("bakefile") as HTMLInputElement | null;
  if (!input) {
    const row = document.createElement("span");
    row.className = "row tools";
    row.id = "bake-row";
    const what = document.createElement("span");
    what.id = "bake-name";
    const label = document.createElement("label");
    label.className = "file";
    label.title = "any .glb prtkit writes (or drop one on the page): shown instead of this one";
    input = document.createElement("input");
    Object.assign(input, { id: "bakefile", type: "file", accept: ".glb,model/gltf-binary" });
    label.append("open bake… ", input);
    row.append(what, label);
    $("panel-body").prepend(row);
  }
  $("bake-name").textContent = shown;
  return input;
}
