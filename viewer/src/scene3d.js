// The 3D view: the scan's points, one labelled box per object, one line per relationship.
// Everything is added in the scene graph's own z-up frame inside a group turned to three.js's y-up:
// rotation.x = -90 deg maps (x, y, z) to (x, z, -y), the same map the GLB export documents.

import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { evidenceTitle, isWeak } from "./evidence.js";

const EDGE_COLOR = new THREE.Color(0x8a94a6);
const EDGE_SELECTED = new THREE.Color(0xffd166);
const MATCH_COLOR = new THREE.Color(0xffd166);
const CLICK_SLOP_PX = 5;

/** A stable colour per label (hue from a string hash), so a class looks the same everywhere. */
export function labelColor(label) {
  let h = 2166136261;
  for (let i = 0; i < label.length; i++) h = Math.imul(h ^ label.charCodeAt(i), 16777619);
  return new THREE.Color().setHSL(((h >>> 0) % 360) / 360, 0.7, 0.6);
}

export class SceneView {
  constructor(container, labelLayer, { onPick } = {}) {
    this.container = container;
    this.labelLayer = labelLayer;
    this.onPick = onPick || (() => {});
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    this.renderer.setClearColor(0x14161c);
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.world = new THREE.Group();
    this.world.rotation.x = -Math.PI / 2; // z-up data, y-up viewer
    this.scene.add(this.world);
    this.camera = new THREE.PerspectiveCamera(55, 1, 0.01, 500);
    this.camera.position.set(6, 6, 6);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener("change", () => this.requestRender());
    this.world.add(new THREE.AxesHelper(0.5)); // the data's axes: red x, green y, blue z (up)
    this.grid = new THREE.GridHelper(20, 20, 0x2c3140, 0x22262f);
    this.scene.add(this.grid);
    this.objects = new Map(); // id -> {obj, group, fill, edges, label}
    this.relationships = [];
    this.cloud = null;
    this.selected = null;
    this.matches = null;
    this.framed = false;
    this.lastFramed = null;
    this.labelMode = "tidy";
    this.hovered = null;
    this.raycaster = new THREE.Raycaster();
    this._renderQueued = false;
    this._bindPicking();
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
  }

  resize() {
    const w = Math.max(1, this.container.clientWidth);
    const h = Math.max(1, this.container.clientHeight);
    this.renderer.setSize(w, h, false);
    const changed = Math.abs(this.camera.aspect - w / h) > 1e-3;
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    if (changed && this.lastFramed) this.frame(this.lastFramed); // keep the scene inside a new shape
    this.requestRender();
  }

  requestRender() {
    if (this._renderQueued) return;
    this._renderQueued = true;
    requestAnimationFrame(() => {
      this._renderQueued = false;
      this.render();
    });
  }

  render() {
    this.controls.update();
    this.renderer.render(this.scene, this.camera);
    this._placeLabels();
  }

  // ------------------------------------------------------------------ content

  setCloud(cloud) {
    if (this.cloud) {
      this.world.remove(this.cloud);
      this.cloud.geometry.dispose();
    }
    this.cloud = null;
    if (cloud && cloud.positions.length) {
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute("position", new THREE.BufferAttribute(cloud.positions, 3));
      if (cloud.colors) geometry.setAttribute("color", new THREE.BufferAttribute(cloud.colors, 3));
      const material = new THREE.PointsMaterial({ size: 2, sizeAttenuation: false, vertexColors: !!cloud.colors, color: cloud.colors ? 0xffffff : 0xb0b8c8 });
      this.cloud = new THREE.Points(geometry, material);
      this.world.add(this.cloud);
    }
    this.frameAll();
    this.requestRender();
  }

  /** Frame the cloud and every box together. */
  frameAll() {
    const box = new THREE.Box3();
    if (this.cloud) box.union(this._bounds(this.cloud));
    for (const entry of this.objects.values()) box.union(this._bounds(entry.group));
    if (!box.isEmpty()) this.frame(box);
  }

  /** Each object's 8 box corners in normalised device coordinates (x, y in [-1, 1] = on screen). */
  projectedBoxes() {
    this.scene.updateMatrixWorld(true);
    const v = new THREE.Vector3();
    const out = {};
    for (const [id, entry] of this.objects) {
      const corners = [];
      for (const cx of [-0.5, 0.5]) for (const cy of [-0.5, 0.5]) for (const cz of [-0.5, 0.5]) {
        v.set(cx, cy, cz).applyMatrix4(entry.group.matrixWorld).project(this.camera);
        corners.push([v.x, v.y, v.z]);
      }
      out[id] = corners;
    }
    return out;
  }

  cloudPointCount() {
    return this.cloud ? this.cloud.geometry.getAttribute("position").count : 0;
  }

  /** "tidy": labels that would overlap a nearer one are hidden; "all": every label. */
  setLabelMode(mode) {
    this.labelMode = mode;
    this.requestRender();
  }

  hover(id) {
    this.hovered = id;
    this.requestRender();
  }

  clear() {
    for (const entry of this.objects.values()) this._removeObject(entry);
    this.objects.clear();
    this.relationships = [];
    this._rebuildEdges();
    this.selected = null;
    this.matches = null;
    this.framed = !!this.cloud;
    this.requestRender();
  }

  addObject(obj) {
    const old = this.objects.get(obj.id);
    if (old) this._removeObject(old);
    const color = labelColor(obj.label);
    const group = new THREE.Group();
    group.position.set(...obj.center);
    group.rotation.z = obj.yaw || 0;
    group.scale.set(...obj.size);
    const unit = new THREE.BoxGeometry(1, 1, 1);
    const fill = new THREE.Mesh(unit, new THREE.MeshBasicMaterial({ color, transparent: true, opacity: 0.12, depthWrite: false }));
    fill.userData.objectId = obj.id;
    const edges = new THREE.LineSegments(new THREE.EdgesGeometry(unit), new THREE.LineBasicMaterial({ color }));
    group.add(fill, edges);
    this.world.add(group);
    const label = document.createElement("div");
    label.className = "label";
    label.dataset.id = String(obj.id);
    label.textContent = `${obj.label} #${obj.id}${isWeak(obj) ? " ?" : ""}`;
    label.title = evidenceTitle(obj);
    label.classList.toggle("weak", isWeak(obj));
    label.style.borderColor = `#${color.getHexString()}`;
    label.addEventListener("click", () => this.onPick(obj.id));
    this.labelLayer.appendChild(label);
    this.objects.set(obj.id, { obj, group, fill, edges, label, color });
    if (!this.framed && !this.cloud) {
      this.frame(this._bounds(group).expandByScalar(1.5));
      this.framed = true;
    }
    this._restyle();
    this.requestRender();
  }

  addRelationship(rel) {
    this.relationships.push(rel);
    this._rebuildEdges();
    this.requestRender();
  }

  setGraph(graph) {
    const keepSelected = this.selected;
    this.clear();
    for (const obj of graph.objects) this.addObject(obj);
    this.relationships = [...graph.relationships];
    this._rebuildEdges();
    this.frameAll();
    if (keepSelected !== null && this.objects.has(keepSelected)) this.select(keepSelected);
    this.requestRender();
  }

  select(id) {
    this.selected = this.objects.has(id) ? id : null;
    this._restyle();
    this._rebuildEdges();
    this.requestRender();
  }

  /** Highlight these object ids (a Set), dimming the rest; null clears the highlight. */
  highlight(ids) {
    this.matches = ids && ids.size ? ids : ids ? new Set() : null;
    this._restyle();
    this.requestRender();
  }

  boxCount() {
    return this.objects.size;
  }

  frame(box) {
    // ``box`` is in three.js world (y-up) coordinates.
    if (!box || box.isEmpty()) return;
    const center = box.getCenter(new THREE.Vector3());
    const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 0.5);
    this.controls.target.copy(center);
    const dir = new THREE.Vector3(1, 0.9, 1.2).normalize();
    // the bounding sphere inside the narrower of the two fields of view (a phone is taller than wide)
    const vfov = THREE.MathUtils.degToRad(this.camera.fov);
    const hfov = 2 * Math.atan(Math.tan(vfov / 2) * this.camera.aspect);
    const distance = (radius / Math.sin(Math.min(vfov, hfov) / 2)) * 1.05;
    this.camera.position.copy(center).addScaledVector(dir, distance);
    this.camera.near = radius / 100;
    this.camera.far = distance + radius * 50;
    this.lastFramed = box.clone();
    this.camera.updateProjectionMatrix();
    this.grid.position.set(center.x, box.min.y, center.z);
    this.requestRender();
  }

  // ------------------------------------------------------------------ internals

  /** World-space (y-up) bounds of something inside the z-up group. */
  _bounds(object3d) {
    this.scene.updateMatrixWorld(true);
    return new THREE.Box3().setFromObject(object3d);
  }

  _removeObject(entry) {
    this.world.remove(entry.group);
    entry.fill.geometry.dispose();
    entry.fill.material.dispose();
    entry.edges.geometry.dispose();
    entry.edges.material.dispose();
    entry.label.remove();
  }

  _restyle() {
    for (const [id, entry] of this.objects) {
      const matched = this.matches ? this.matches.has(id) : false;
      const dimmed = this.matches ? !matched : false;
      const chosen = id === this.selected;
      const faded = dimmed || (isWeak(entry.obj) && !chosen && !matched);
      entry.edges.material.color.copy(matched ? MATCH_COLOR : entry.color);
      entry.edges.material.opacity = dimmed ? 0.25 : faded ? 0.4 : 1;
      entry.edges.material.transparent = faded;
      entry.fill.material.opacity = chosen ? 0.35 : matched ? 0.3 : faded ? 0.03 : 0.12;
      entry.label.classList.toggle("selected", chosen);
      entry.label.classList.toggle("match", matched);
      entry.label.classList.toggle("dimmed", dimmed);
    }
  }

  _rebuildEdges() {
    if (this.edgeLines) {
      this.world.remove(this.edgeLines);
      this.edgeLines.geometry.dispose();
      this.edgeLines = null;
    }
    const points = [];
    const colors = [];
    for (const rel of this.relationships) {
      const a = this.objects.get(rel.subject);
      const b = this.objects.get(rel.object);
      if (!a || !b) continue;
      const hot = this.selected !== null && (rel.subject === this.selected || rel.object === this.selected);
      const color = hot ? EDGE_SELECTED : EDGE_COLOR;
      points.push(...a.obj.center, ...b.obj.center);
      colors.push(color.r, color.g, color.b, color.r, color.g, color.b);
    }
    if (!points.length) return;
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.Float32BufferAttribute(points, 3));
    geometry.setAttribute("color", new THREE.Float32BufferAttribute(colors, 3));
    this.edgeLines = new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ vertexColors: true }));
    this.world.add(this.edgeLines);
  }

  _placeLabels() {
    const w = this.container.clientWidth;
    const h = this.container.clientHeight;
    const v = new THREE.Vector3();
    const placed = [];
    const shown = [];
    for (const [id, entry] of this.objects) {
      const [x, y, z] = entry.obj.center;
      v.set(x, y, z + entry.obj.size[2] / 2).applyMatrix4(this.world.matrixWorld).project(this.camera);
      const visible = v.z > -1 && v.z < 1 && Math.abs(v.x) <= 1.1 && Math.abs(v.y) <= 1.1;
      const px = ((v.x + 1) / 2) * w;
      const py = ((1 - v.y) / 2) * h;
      const pinned = id === this.selected || id === this.hovered || (this.matches ? this.matches.has(id) : false);
      shown.push({ entry, visible, px, py, depth: v.z, pinned });
    }
    // pinned labels first, then nearest first: a label that would cover an earlier one is hidden ("tidy")
    shown.sort((a, b) => (b.pinned - a.pinned) || (a.depth - b.depth));
    for (const item of shown) {
      const { entry, px, py } = item;
      let visible = item.visible;
      if (visible && this.labelMode !== "all" && !item.pinned) {
        const lw = entry.label.offsetWidth || 60;
        const lh = entry.label.offsetHeight || 16;
        const rect = [px - lw / 2, py - 1.2 * lh, px + lw / 2, py - 0.2 * lh];
        visible = !placed.some((r) => rect[0] < r[2] && rect[2] > r[0] && rect[1] < r[3] && rect[3] > r[1]);
        if (visible) placed.push(rect);
      } else if (visible) {
        const lw = entry.label.offsetWidth || 60;
        const lh = entry.label.offsetHeight || 16;
        placed.push([px - lw / 2, py - 1.2 * lh, px + lw / 2, py - 0.2 * lh]);
      }
      // off screen: not laid out; hidden by a nearer label: laid out but invisible, so its width stays measurable
      entry.label.style.display = item.visible ? "" : "none";
      entry.label.style.visibility = visible ? "" : "hidden";
      entry.label.classList.toggle("pinned", item.pinned);
      if (visible) entry.label.style.transform = `translate(${px}px, ${py}px) translate(-50%, -120%)`;
    }
  }

  _bindPicking() {
    const canvas = this.renderer.domElement;
    let down = null;
    canvas.addEventListener("pointerdown", (e) => (down = [e.clientX, e.clientY]));
    canvas.addEventListener("pointermove", (e) => {
      if (e.buttons) return;
      const hit = this._pick(e);
      if (hit !== this.hovered) this.hover(hit);
    });
    canvas.addEventListener("pointerup", (e) => {
      if (!down || Math.hypot(e.clientX - down[0], e.clientY - down[1]) > CLICK_SLOP_PX) return;
      this.onPick(this._pick(e));
    });
  }

  _pick(e) {
    const rect = this.renderer.domElement.getBoundingClientRect();
    const ndc = new THREE.Vector2(((e.clientX - rect.left) / rect.width) * 2 - 1, -((e.clientY - rect.top) / rect.height) * 2 + 1);
    this.raycaster.setFromCamera(ndc, this.camera);
    const hits = this.raycaster.intersectObjects([...this.objects.values()].map((o) => o.fill), false);
    return hits.length ? hits[0].object.userData.objectId : null;
  }
}
