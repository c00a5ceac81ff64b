// The page's wiring: the panel, the canvas and the WebGL2 renderer, the file and the environment
// index fetched side by side, then the page of the file's kind.  Which kind a file is and which page
// shows it is decided in kinds/index.ts, nowhere else.
import { openFile } from "../kinds/index";
import { loadEnvIndex, loadModel } from "./loaders";
import type { Params } from "./params";
import { createRenderer } from "./renderer";
import { $, Panel } from "./ui";

export async function startViewer(params: Params): Promise<void> {
  const panel = new Panel(!params.ui, params.panel);
  const canvas = document.createElement("canvas");
  $("stage").append(canvas);
  const { renderer } = createRenderer(canvas);

  const [indexDoc, file] = await Promise.all([
    loadEnvIndex(),
    loadModel(params.model).then(({ buf, name }) => openFile(buf, name)),
  ]);
  await file.show({ params, panel, canvas, renderer, environments: indexDoc.environments });
}
