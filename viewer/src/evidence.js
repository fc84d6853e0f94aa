// How much of the scan backs an object (the server's grounding score, 0-1; absent when not scored).
// Boxes below WEAK_EVIDENCE are drawn faded and marked, so a user sees which objects the scan barely supports.
export const WEAK_EVIDENCE = 0.5;

export function isWeak(obj) {
  return typeof obj.evidence === "number" && obj.evidence < WEAK_EVIDENCE;
}

export function evidenceTitle(obj) {
  return typeof obj.evidence === "number" ? `evidence ${obj.evidence.toFixed(2)}${isWeak(obj) ? " (weak)" : ""}` : "";
}
