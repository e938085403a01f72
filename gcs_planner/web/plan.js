// Planning: queue a plan, follow its progress events (progress bar, convergence chart, the
// live best path), cancel it; show a finished plan (path, waypoints, verdict, numbers, profile,
// downloads); list earlier plans and overlay the selected ones. Each progress event's arrival
// and the frame that shows it are logged in window.__progressLog (what the browser test reads).

import { del, get, post } from "./api.js";
import { drawChart } from "./charts.js";
import { heightAt, parseWaypoints, toLocal } from "./geo.js";

const FINAL = new Set(["feasible", "infeasible", "failed", "cancelled"]);
const RELATIVE_FRAMES = new Set([3, 6]); // MAV_FRAME_GLOBAL_RELATIVE_ALT(_INT): above home
const TERRAIN_FRAMES = new Set([10, 11]); // MAV_FRAME_GLOBAL_TERRAIN_ALT(_INT): above ground
const PROGRESS_LOG_LIMIT = 10000;
const fmt = (v, digits = 1) => (v == null || !Number.isFinite(v) ? "—" : v.toFixed(digits));

export class Planner {
  constructor({ map, panel, terrainMeta, notify, onPlanShown }) {
    this.map = map;
    this.panel = panel;
    this.terrainMeta = terrainMeta; // (scenario) => Promise<meta>
    this.notify = notify;
    this.onPlanShown = onPlanShown;
    this.$ = (id) => document.getElementById(id);
    this.current = null;
    this.source = null;
    this.history = [];
    this.overlay = new Set();
  }

  body() {
    const number = (id) => Number(this.$(id).value);
    return {
      scenario: this.panel.scenario,
      algorithm: this.$("algorithm").value,
      particles: number("particles"),
      iterations: number("iterations"),
      nodes: number("nodes"),
      seed: number("seed"),
    };
  }

  async start() {
    const created = await post("/v1/plans", this.body());
    this.current = created.id;
    this.history = [];
    this.map.clearResults();
    this.setRunning(true, "queued");
    this.follow(created.id, structuredClone(this.panel.scenario));
    await this.refreshList();
  }

  setRunning(running, text) {
    this.$("plan-start").disabled = running;
    this.$("plan-cancel").disabled = !running;
    this.$("plan-state").textContent = text;
  }

  follow(id, scenario) {
    if (this.source) this.source.close();
    const source = new EventSource(`/v1/plans/${id}/events`);
    this.source = source;
    const onEvent = (message) => {
      const receivedMs = performance.now();
      const event = JSON.parse(message.data);
      const bar = this.$("plan-progress");
      if (event.of > 0) {
        bar.max = event.of;
        bar.value = event.iteration;
      }
      if (event.best_cost != null && event.iteration > 0) {
        const last = this.history.at(-1);
        if (last && event.iteration < last[0]) this.history.push([NaN, NaN]); // a retry
        this.history.push([event.iteration, event.best_cost]);
        this.drawConvergence(this.history.filter(([x]) => Number.isFinite(x)));
      }
      if (event.best_path) this.map.drawLivePath(scenario, event.best_path);
      const text = event.of ? `${event.status}: iteration ${event.iteration} of ${event.of}` : event.status;
      this.setRunning(!FINAL.has(event.status), text);
      logProgress(id, event, receivedMs);
      if (FINAL.has(event.status)) {
        finished = true; // the service ends the stream after this event; then close it
        if (event.error) this.notify(`plan ${event.status}: ${event.error}`);
        this.show(id).catch((error) => this.notify(error.message));
        this.refreshList().catch((error) => this.notify(error.message));
      }
    };
    let finished = false;
    source.addEventListener("progress", onEvent);
    source.addEventListener("done", onEvent);
    source.addEventListener("error", () => {
      if (!finished) return; // a dropped stream reconnects (with Last-Event-ID)
      source.close();
      if (this.source === source) this.source = null;
    });
  }

  async cancel() {
    if (!this.current) return;
    const answer = await del(`/v1/plans/${this.current}`);
    this.$("plan-state").textContent = `cancel requested: ${answer.status}`;
  }

  drawConvergence(points) {
    drawChart(this.$("convergence"), {
      series: [{ points, colour: "#1565c0", name: "convergence-line" }],
      xLabel: "iteration",
      yLabel: "best cost",
    });
  }

  async load(id) {
    const plan = await get(`/v1/plans/${id}`);
    const scenario = plan.request.scenario;
    let waypoints = [];
    if (plan.exports.includes("mission.waypoints")) {
      const text = await get(`/v1/plans/${id}/mission.waypoints`, { text: true });
      waypoints = parseWaypoints(text).map((w) => ({ ...w, ...toLocal(scenario.origin, w.lat, w.lon) }));
    }
    return { plan, scenario, waypoints };
  }

  async show(id) {
    const { plan, scenario, waypoints } = await this.load(id);
    this.current = id;
    this.map.clearResults();
    const report = plan.report;
    const verdict = this.$("verdict");
    verdict.className = plan.status;
    verdict.textContent = `Plan ${id.slice(0, 8)}: ${plan.status}${plan.error ? ` (${plan.error})` : ""}`;
    this.renderNumbers(report);
    this.renderDownloads(plan);
    this.colours = new Map();
    if (report && report.path_local && report.path_local.length > 1) {
      this.colours.set(id, this.map.drawResult(0, report.path_local, waypoints.filter((w) => w.seq > 0)));
      const meta = await this.terrainMeta(scenario);
      if (meta) this.drawProfile(meta, scenario, report.path_local, waypoints);
    }
    if (report && report.history) this.drawConvergence(report.history.map((v, i) => [i + 1, v]));
    this.onPlanShown(scenario);
    let index = 1;
    for (const other of this.overlay) {
      if (other === id) continue;
      const extra = await this.load(other);
      if (!extra.plan.report) continue;
      const colour = this.map.drawResult(index++, extra.plan.report.path_local, extra.waypoints.filter((w) => w.seq > 0));
      this.colours.set(other, colour);
    }
    this.markList();
  }

  renderNumbers(report) {
    const table = this.$("numbers");
    table.replaceChildren();
    if (!report) return;
    const rows = [
      ["Length", `${fmt(report.path_length_m, 0)} m`],
      ["Min AGL", `${fmt(report.min_agl_m)} m`],
      ["Min threat clearance", report.min_threat_clearance_m == null ? "no threats" : `${fmt(report.min_threat_clearance_m)} m`],
      ["Run time", `${fmt(report.runtime_s, 2)} s`],
      ["Cost", fmt(report.cost && report.cost.total, 2)],
    ];
    for (const reason of report.reasons || []) rows.push(["Reason", reason]);
    for (const [name, value] of rows) {
      const row = table.insertRow();
      row.insertCell().textContent = name;
      row.insertCell().textContent = value;
    }
  }

  renderDownloads(plan) {
    const links = plan.exports.map((name) => {
      const link = document.createElement("a");
      link.href = `/v1/plans/${plan.id}/${name}`;
      link.download = "";
      link.textContent = `Download ${name}`;
      return link;
    });
    this.$("downloads").replaceChildren(...links);
  }

  drawProfile(meta, scenario, path, waypoints) {
    let distance = 0;
    const along = path.map((p, i) => {
      if (i > 0) distance += Math.hypot(p[0] - path[i - 1][0], p[1] - path[i - 1][1]);
      return [distance, p];
    });
    const ground = along.map(([d, p]) => [d, heightAt(meta, p[0], p[1])]);
    const band = ground.map(([d, h]) => [d, h + scenario.uav.min_agl_m, h + scenario.uav.max_agl_m]);
    const home = waypoints.find((w) => w.seq === 0);
    const marks = [];
    for (const w of waypoints.filter((item) => item.seq > 0)) {
      let best = 0;
      let bestGap = Infinity;
      along.forEach(([, p], i) => {
        const gap = Math.hypot(p[0] - w.x, p[1] - w.y);
        if (gap < bestGap) (bestGap = gap), (best = i);
      });
      const base = TERRAIN_FRAMES.has(w.frame) ? heightAt(meta, w.x, w.y) : RELATIVE_FRAMES.has(w.frame) && home ? home.alt : 0;
      marks.push([along[best][0], w.alt + base]);
    }
    drawChart(this.$("profile"), {
      bands: [{ points: band, colour: "rgba(76, 175, 80, 0.25)" }],
      series: [
        { points: ground, colour: "#6d4c41", name: "profile-terrain" },
        { points: along.map(([d, p]) => [d, p[2]]), colour: "#1565c0", width: 1.6, name: "profile-path" },
        { points: marks, colour: "#e65100", markers: true, name: "profile-waypoint" },
      ],
      xLabel: "distance along the path (m)",
      yLabel: "m AMSL",
    });
  }

  async refreshList() {
    const page = await get("/v1/plans?limit=20");
    const list = this.$("plan-list");
    list.replaceChildren(
      ...page.items.map((item) => {
        const li = document.createElement("li");
        li.dataset.plan = item.id;
        const box = document.createElement("input");
        box.type = "checkbox";
        box.id = `overlay-${item.id}`;
        box.checked = this.overlay.has(item.id);
        box.addEventListener("change", () => {
          if (box.checked) this.overlay.add(item.id);
          else this.overlay.delete(item.id);
          const first = [...this.overlay][0] || this.current;
          if (first) this.show(first).catch((error) => this.notify(error.message));
        });
        const label = document.createElement("label");
        label.htmlFor = box.id;
        label.textContent = `overlay ${item.name || "plan"} ${item.id.slice(0, 8)}: ${item.status}`;
        const open = document.createElement("button");
        open.type = "button";
        open.textContent = "Show";
        open.setAttribute("aria-label", `Show plan ${item.id.slice(0, 8)}`);
        open.addEventListener("click", () => this.show(item.id).catch((error) => this.notify(error.message)));
        li.append(box, label, open);
        return li;
      }),
    );
    this.markList();
  }

  markList() {
    for (const li of this.$("plan-list").children) {
      li.classList.toggle("current", li.dataset.plan === this.current);
      const colour = this.colours && this.colours.get(li.dataset.plan);
      li.style.borderLeft = colour ? `5px solid ${colour}` : "5px solid transparent";
    }
  }
}

// arrival, end of its handling and the next frame (requestAnimationFrame) of a progress event
function logProgress(plan, event, receivedMs) {
  const log = (window.__progressLog ??= []);
  if (log.length >= PROGRESS_LOG_LIMIT) log.shift();
  const entry = { plan, iteration: event.iteration, status: event.status, receivedMs, handledMs: performance.now(), drawnMs: null };
  log.push(entry);
  requestAnimationFrame(() => (entry.drawnMs = performance.now()));
}
