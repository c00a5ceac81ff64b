// The viewer's one error type: a title and a message, shown in the page by
// ui.ts (showError).  Plain ES module so that the readers that throw it
// (kinds/*/, e.g. kinds/sh/bake_glb.js) load under `node --test` too.

export class ViewerError extends Error {
  /**
   * @param {string} title what failed, the heading of the page's error box
   * @param {string} message the details, with what to do about it
   */
  constructor(title, message) {
    super(message);
    this.title = title;
  }
}
