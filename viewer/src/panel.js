// The side panel: status line, object list, the selected object's relationships, query hits.

import { evidenceTitle, isWeak } from "./evidence.js";

function el(tag, className, text) {
  const node = document.createElement(tag);
  if (className) node.className = className;
  if (text !== undefined) node.textContent = text;
  return node;
}

export class Panel {
  constructor(root, { onSelect, onHover = () => {} }) {
    this.statusEl = root.querySelector("#status");
    this.countsEl = root.querySelector("#counts");
    this.objectList = root.querySelector("#objects");
    this.relList = root.querySelector("#relationships");
    this.selectedTitle = root.querySelector("#selected-title");
    this.queryResults = root.querySelector("#query-results");
    this.onSelect = onSelect;
    this.onHover = onHover;
    this.filterInput = root.querySelector("#object-filter");
    this.filterInput.addEventListener("input", () => this._applyFilter());
    this.objects = new Map();
    this.relationships = [];
    this.selected = null;
  }

  status(text, kind = "info") {
    this.statusEl.textContent = text;
    this.statusEl.dataset.kind = kind;
  }

  clear() {
    this.objects.clear();
    this.relationships = [];
    this.selected = null;
    this.objectList.replaceChildren();
    this.queryResults.replaceChildren();
    this._renderRelationships();
    this._counts();
  }

  addObject(obj) {
    const existing = this.objectList.querySelector(`li[data-id="${obj.id}"]`);
    if (existing) existing.remove();
    this.objects.set(obj.id, obj);
    const item = el("li", "object-item");
    item.dataset.id = String(obj.id);
    const [x, y, z] = obj.center.map((v) => v.toFixed(2));
    item.append(el("span", "name", `${obj.label} #${obj.id}`), el("span", "where", `(${x}, ${y}, ${z})`));
    item.title = evidenceTitle(obj);
    item.classList.toggle("weak", isWeak(obj));
    item.tabIndex = 0; // keyboard: Tab to a row, Enter or Space selects it
    item.addEventListener("click", () => this.onSelect(obj.id));
    item.addEventListener("keydown", (e) => {
      if (e.key === "Enter" || e.key === " ") {
        e.preventDefault();
        this.onSelect(obj.id);
      }
    });
    item.addEventListener("mouseenter", () => this.onHover(obj.id));
    item.addEventListener("mouseleave", () => this.onHover(null));
    item.addEventListener("focus", () => this.onHover(obj.id));
    item.addEventListener("blur", () => this.onHover(null));
    this.objectList.appendChild(item);
    this._applyFilter(item);
    this._counts();
  }

  addRelationship(rel) {
    this.relationships.push(rel);
    if (this.selected !== null && (rel.subject === this.selected || rel.object === this.selected)) {
      this._renderRelationships();
    }
    this._counts();
  }

  setGraph(graph) {
    const keep = this.selected;
    this.clear();
    for (const obj of graph.objects) this.addObject(obj);
    this.relationships = [...graph.relationships];
    this._counts();
    if (keep !== null && this.objects.has(keep)) this.select(keep);
  }

  select(id) {
    this.selected = this.objects.has(id) ? id : null;
    for (const item of this.objectList.children) {
      item.classList.toggle("selected", Number(item.dataset.id) === this.selected);
    }
    this._renderRelationships();
  }

  /** Show a QueryResult; returns the Set of matched object ids (answers and relationship ends). */
  showQuery(result) {
    this.queryResults.replaceChildren();
    const ids = new Set();
    for (const hit of result.objects) {
      ids.add(hit.object.id);
      const item = el("li", "hit", `${hit.object.label} #${hit.object.id}  ${hit.score.toFixed(2)}`);
      item.addEventListener("click", () => this.onSelect(hit.object.id));
      this.queryResults.appendChild(item);
    }
    for (const hit of result.relationships) {
      ids.add(hit.subject.id);
      ids.add(hit.object.id);
      this.queryResults.appendChild(el("li", "hit rel", `${hit.text}  ${hit.score.toFixed(2)}`));
    }
    if (!result.objects.length && !result.relationships.length) this.queryResults.appendChild(el("li", "none", "no matches"));
    for (const item of this.objectList.children) item.classList.toggle("match", ids.has(Number(item.dataset.id)));
    return ids;
  }

  /** Hide the rows whose "label #id" does not contain the filter text. */
  _applyFilter(only) {
    const text = this.filterInput.value.trim().toLowerCase();
    for (const item of only ? [only] : this.objectList.children) {
      const obj = this.objects.get(Number(item.dataset.id));
      item.hidden = !!text && !(obj && `${obj.label} #${obj.id}`.toLowerCase().includes(text));
    }
  }

  _name(id) {
    const obj = this.objects.get(id);
    return obj ? `${obj.label} #${id}` : `#${id}`;
  }

  _renderRelationships() {
    this.relList.replaceChildren();
    if (this.selected === null) {
      this.selectedTitle.textContent = "Click an object to see its relationships";
      return;
    }
    this.selectedTitle.textContent = `Relationships of ${this._name(this.selected)}`;
    const mine = this.relationships.filter((r) => r.subject === this.selected || r.object === this.selected);
    for (const rel of mine) {
      const item = el("li", "relationship", `${this._name(rel.subject)} ${rel.predicate} ${this._name(rel.object)}`);
      const other = rel.subject === this.selected ? rel.object : rel.subject;
      item.tabIndex = 0;
      item.addEventListener("click", () => this.onSelect(other));
      item.addEventListener("keydown", (e) => e.key === "Enter" && this.onSelect(other));
      this.relList.appendChild(item);
    }
    if (!mine.length) this.relList.appendChild(el("li", "none", "none"));
  }

  _counts() {
    this.countsEl.textContent = `${this.objects.size} objects, ${this.relationships.length} relationships`;
  }
}
