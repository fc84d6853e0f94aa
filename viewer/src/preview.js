// The server's scan preview of a stored graph (server/previews.py): "GW3P", uint32 n, n*3 float32, n*3 uint8.

export function decodePreview(buffer) {
  const bytes = new Uint8Array(buffer);
  if (bytes.length < 8 || String.fromCharCode(...bytes.subarray(0, 4)) !== "GW3P") throw new Error("not a preview");
  const count = new DataView(buffer).getUint32(4, true);
  if (bytes.length !== 8 + 15 * count) throw new Error("preview length does not match its point count");
  const positions = new Float32Array(buffer.slice(8, 8 + 12 * count));
  const rgb = bytes.subarray(8 + 12 * count);
  const colors = new Float32Array(3 * count);
  for (let i = 0; i < colors.length; i++) colors[i] = rgb[i] / 255;
  return { positions, colors, count, kind: "preview" };
}
