// The configured vehicles: link status, live state (position, heading, trail, current item)
// on the map, uploading the shown plan (mission, fence, rally) with its read-back verdict, and
// commands behind a confirmation, reporting a threat while it flies (replan.js). Each part appears only when the service has its routes.

import { get, post } from "./api.js";
import { toLocal } from "./geo.js";
import { threatControls } from "./replan.js";

const COMMANDS = ["arm", "disarm", "start", "hold", "resume", "rtl", "land"];
const TRAIL_POINTS = 500;

function element(tag, text, attrs = {}) {
  const node = document.createElement(tag);
  if (text !== undefined) node.textContent = text;
  for (const [key, value] of Object.entries(attrs)) node.setAttribute(key, value);
  return node;
}

export class Vehicles {
  constructor({ container, map, origin, scenario, currentPlan, notify }) {
    this.container = container;
    this.map = map;
    this.origin = origin; // () => {lat_deg, lon_deg}
    this.scenario = scenario; // () => the shown scenario
    this.currentPlan = currentPlan; // () => plan id or null
    this.notify = notify;
    this.sources = [];
  }

  async start() {
    const paths = Object.keys((await get("/openapi.json")).paths);
    const has = (path) => paths.includes(path);
    if (!has("/v1/vehicles")) {
      this.container.replaceChildren(element("p", "no vehicle routes"));
      return;
    }
    this.routes = {
      detail: has("/v1/vehicles/{name}"),
      events: has("/v1/vehicles/{name}/events"),
      track: has("/v1/vehicles/{name}/track"),
      commands: has("/v1/vehicles/{name}/commands"),
      uploads: has("/v1/plans/{plan_id}/uploads"),
      threats: has("/v1/vehicles/{name}/threats"),
    };
    const vehicles = await get("/v1/vehicles");
    if (!vehicles.length) {
      this.container.replaceChildren(element("p", "No vehicles are configured on the server."));
      return;
    }
    this.container.replaceChildren(...vehicles.map((vehicle) => this.card(vehicle)));
  }

  card(vehicle) {
    const box = element("section", undefined, { class: "vehicle", "aria-label": `Vehicle ${vehicle.name}` });
    box.append(element("h2", `${vehicle.name} (${vehicle.profile})`));
    const link = element("p", this.routes.detail ? "link: …" : "no vehicle detail route", { role: "status" });
    const state = element("p", "", { class: "vehicle-state" });
    box.append(link, state);
    const trail = [];
    const layerKey = `vehicle-${vehicle.name}`;
    const showState = (s) => {
      const p = s.position;
      const parts = [s.connected ? "connected" : "silent", s.armed ? "armed" : "disarmed", s.mode || "mode ?"];
      if (s.mission) parts.push(`item ${s.mission.current_seq ?? "?"}/${s.mission.total ?? "?"}`);
      if (p) parts.push(`${p.lat_deg.toFixed(6)}, ${p.lon_deg.toFixed(6)}, ${p.alt_rel_m.toFixed(0)} m`);
      if (s.heading_deg != null) parts.push(`heading ${s.heading_deg.toFixed(0)}°`);
      state.textContent = parts.join(" · ");
      if (p) {
        const local = toLocal(this.origin(), p.lat_deg, p.lon_deg);
        trail.push(local);
        if (trail.length > TRAIL_POINTS) trail.shift();
        this.map.drawVehicle(layerKey, trail, local, s.heading_deg);
      }
    };
    if (this.routes.detail) {
      get(`/v1/vehicles/${encodeURIComponent(vehicle.name)}`)
        .then((detail) => {
          link.textContent = `link: ${detail.link.open ? "open" : "closed"}${detail.link.error ? ` (${detail.link.error})` : ""}`;
          showState(detail.state);
        })
        .catch((error) => (link.textContent = `link: ${error.message}`));
    }
    if (this.routes.track) {
      get(`/v1/vehicles/${encodeURIComponent(vehicle.name)}/track`)
        .then((track) => trail.push(...track.points.map((p) => toLocal(this.origin(), p.lat_deg, p.lon_deg))))
        .catch(() => {});
    }
    if (this.routes.events) {
      const source = new EventSource(`/v1/vehicles/${encodeURIComponent(vehicle.name)}/events`);
      const onState = (message) => showState(JSON.parse(message.data));
      source.addEventListener("state", onState);
      source.addEventListener("change", onState);
      this.sources.push(source);
    }
    if (this.routes.uploads) box.append(this.uploadControls(vehicle));
    if (this.routes.commands) box.append(this.commandControls(vehicle));
    if (this.routes.threats) {
      box.append(threatControls({ vehicle, map: this.map, scenario: this.scenario, notify: this.notify }));
    }
    return box;
  }

  uploadControls(vehicle) {
    const group = element("div", undefined, { role: "group", "aria-label": `Upload to ${vehicle.name}` });
    const boxes = ["mission", "fence", "rally"].map((part) => {
      const id = `up-${vehicle.name}-${part}`;
      const input = element("input", undefined, { type: "checkbox", id });
      input.checked = true;
      input.dataset.part = part;
      const label = element("label", part, { for: id });
      group.append(input, label);
      return input;
    });
    const button = element("button", "Upload shown plan", { type: "button" });
    const status = element("p", "", { role: "status" });
    button.addEventListener("click", async () => {
      const plan = this.currentPlan();
      if (!plan) return this.notify("show a finished plan first");
      try {
        const { exports } = await get(`/v1/plans/${plan}`);
        const parts = boxes
          .filter((b) => b.checked && exports.includes(`${b.dataset.part}.waypoints`))
          .map((b) => b.dataset.part);
        if (!parts.length) throw new Error(`plan ${plan.slice(0, 8)} has none of the chosen parts to upload`);
        status.textContent = `uploading ${parts.join(", ")}…`;
        const created = await post(`/v1/plans/${plan}/uploads`, { vehicle: vehicle.name, parts });
        await this.watchUpload(created.id, status);
      } catch (error) {
        this.notify(error.message);
      }
    });
    group.append(button, element("progress", undefined, { max: "1", value: "0", "aria-label": "Upload progress" }), status);
    return group;
  }

  async watchUpload(id, status) {
    const bar = status.previousElementSibling;
    for (let i = 0; i < 600; i += 1) {
      const upload = await get(`/v1/uploads/${id}`);
      const parts = upload.parts || [];
      const done = parts.filter((p) => p.status !== "not_sent").length;
      bar.max = Math.max(parts.length, 1);
      bar.value = upload.status === "verified" ? bar.max : done;
      const verdict = upload.readback ? (upload.readback.matches ? "read-back matches" : `read-back differs: ${upload.readback.differences.join("; ")}`) : "";
      status.textContent = `${upload.status}${verdict ? `: ${verdict}` : ""}${upload.error ? ` (${upload.error})` : ""}`;
      if (upload.status === "verified" || upload.status === "failed") return;
      await new Promise((resolve) => setTimeout(resolve, 300));
    }
  }

  commandControls(vehicle) {
    const group = element("div", undefined, { class: "commands", role: "group", "aria-label": `Commands for ${vehicle.name}` });
    const send = async (command, seq) => {
      if (!window.confirm(`Send "${command}${seq != null ? ` ${seq}` : ""}" to ${vehicle.name}?`)) return;
      try {
        const body = seq != null ? { command, seq } : { command };
        const reply = await post(`/v1/vehicles/${encodeURIComponent(vehicle.name)}/commands`, body);
        this.notify(`${vehicle.name}: ${command} ${reply.result}`, true);
      } catch (error) {
        this.notify(error.message);
      }
    };
    for (const command of COMMANDS) {
      const button = element("button", command, { type: "button" });
      button.addEventListener("click", () => send(command));
      group.append(button);
    }
    const seqId = `seq-${vehicle.name}`;
    const seq = element("input", undefined, { type: "number", min: "0", id: seqId, value: "1" });
    const go = element("button", "Fly item", { type: "button" });
    go.addEventListener("click", () => send("set_current", Number(seq.value)));
    group.append(element("label", "item", { for: seqId }), seq, go);
    return group;
  }
}
