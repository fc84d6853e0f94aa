// Which upload field a dropped file belongs in, and how to preview it.

import { PlyError, parseHeader, parsePly, parseSplat } from "./ply.js";

const GAUSSIAN_EXTENSIONS = [".splat", ".spz", ".ksplat"];
const SPLAT_PLY_PROPERTIES = ["f_dc_0", "opacity", "packed_position"];

/** "gaussians" or "point_cloud": the multipart field name the server expects. */
export function modalityOf(fileName, buffer) {
  const name = fileName.toLowerCase();
  if (GAUSSIAN_EXTENSIONS.some((ext) => name.endsWith(ext))) return "gaussians";
  if (name.endsWith(".ply")) {
    try {
      const header = parseHeader(buffer);
      const props = header.elements.flatMap((e) => e.props.map((p) => p.name));
      if (SPLAT_PLY_PROPERTIES.some((p) => props.includes(p))) return "gaussians";
    } catch {
      // the server will say what is wrong with it
    }
  }
  return "point_cloud";
}

/** Points to draw, or null (with a reason) for formats the browser does not preview. */
export function previewOf(fileName, buffer, maxPoints) {
  const name = fileName.toLowerCase();
  try {
    if (name.endsWith(".ply")) return { cloud: parsePly(buffer, maxPoints), reason: null };
    if (name.endsWith(".splat")) return { cloud: parseSplat(buffer, maxPoints), reason: null };
  } catch (err) {
    if (err instanceof PlyError) return { cloud: null, reason: `${err.code}: ${err.message}` };
    throw err;
  }
  return { cloud: null, reason: "no in-browser preview for this format: the server's preview appears with the graph" };
}
