// Reporting a pop-up threat while a vehicle flies: the threat's centre and radius (typed, or
// pressed and dragged on the map), the service's answer (not needed / re-planning), and the
// re-plan followed to its end with its route and the new threat's zone drawn on the map.

import { get, post } from "./api.js";

const FINAL = new Set(["feasible", "infeasible", "failed", "cancelled"]);
const POLL_MS = 300;
const POLL_LIMIT = 600;

function element(tag, text, attrs = {}) {
  const node = document.createElement(tag);
  if (text !== undefined) node.textContent = text;
  for (const [key, value] of Object.entries(attrs)) node.setAttribute(key, value);
  return node;
}

function numberField(group, id, label, value) {
  const input = element("input", undefined, { type: "number", id, step: "any", value: String(value) });
  group.append(element("label", label, { for: id }), input);
  return input;
}

export function threatControls({ vehicle, map, scenario, notify }) {
  const name = vehicle.name;
  const group = element("div", undefined, { class: "report-threat", role: "group", "aria-label": `Report a threat to ${name}` });
  const x = numberField(group, `threat-x-${name}`, "threat x (m)", 0);
  const y = numberField(group, `threat-y-${name}`, "threat y (m)", 0);
  const radius = numberField(group, `threat-r-${name}`, "threat radius (m)", 200);
  const top = element("input", undefined, { type: "number", id: `threat-top-${name}`, step: "any", placeholder: "none" });
  group.append(element("label", "threat top AMSL (m)", { for: top.id }), top);
  const pick = element("button", "Draw on map", { type: "button" });
  pick.addEventListener("click", () =>
    map.pickCircle((cx, cy, r) => {
      x.value = String(Math.round(cx));
      y.value = String(Math.round(cy));
      radius.value = String(Math.round(r));
    }),
  );
  const send = element("button", "Report a threat", { type: "button" });
  const status = element("p", "", { role: "status", class: "replan-status" });
  send.addEventListener("click", async () => {
    const threat = { x_m: Number(x.value), y_m: Number(y.value), radius_m: Number(radius.value) };
    if (top.value.trim() !== "") threat.top_m = Number(top.value);
    try {
      status.textContent = "checking the remaining route…";
      const answer = await post(`/v1/vehicles/${encodeURIComponent(name)}/threats`, { threats: [threat] });
      if (answer.outcome !== "replanning") {
        status.textContent = `not needed: the remaining route of plan ${answer.plan_id.slice(0, 8)} avoids it`;
        return;
      }
      status.textContent = `re-planning: plan ${answer.id.slice(0, 8)} queued`;
      await followReplan({ id: answer.id, vehicle: name, threat, map, scenario, status });
    } catch (error) {
      status.textContent = "";
      notify(`${name}: ${error.message}`);
    }
  });
  group.append(pick, send, status);
  return group;
}

async function followReplan({ id, vehicle, threat, map, scenario, status }) {
  for (let i = 0; i < POLL_LIMIT; i += 1) {
    const plan = await get(`/v1/plans/${id}`);
    status.textContent = `re-planning: plan ${id.slice(0, 8)} ${plan.status}`;
    if (FINAL.has(plan.status)) {
      const report = plan.report || {};
      const path = report.path_local && report.path_local.length > 1 ? report.path_local : null;
      map.drawReplan(`replan-${vehicle}`, path, threat, scenario().uav);
      const outcome = report.outcome ? `: ${report.outcome}` : "";
      const why = plan.error ? ` (${plan.error})` : "";
      status.textContent = `re-plan ${id.slice(0, 8)} ${plan.status}${outcome}${why}`;
      return;
    }
    await new Promise((resolve) => setTimeout(resolve, POLL_MS));
  }
  status.textContent = `re-plan ${id.slice(0, 8)}: still running, no longer followed`;
}
