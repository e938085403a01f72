// The page's wiring: access (token), terrain, map tools, scenario panel, planner, vehicles.

import { get, request, setToken, token } from "./api.js";
import { toLatLon } from "./geo.js";
import { PlanMap } from "./map.js";
import { Planner } from "./plan.js";
import { ScenarioPanel } from "./scenario.js";
import { Vehicles } from "./vehicles.js";

const $ = (id) => document.getElementById(id);
const metaCache = new Map();

function notify(message, ok = false) {
  const box = $("message");
  box.textContent = message;
  box.className = ok ? "ok" : "";
  box.hidden = false;
}

function act(action) {
  return async (...args) => {
    try {
      await action(...args);
    } catch (error) {
      notify(error.message);
    }
  };
}

function terrainUrls(terrain) {
  if (terrain && terrain.builtin) return `/v1/terrains/builtin/${encodeURIComponent(terrain.builtin)}/hillshade`;
  if (terrain && terrain.id) return `/v1/terrains/${encodeURIComponent(terrain.id)}/hillshade`;
  return null;
}

async function terrainMeta(scenario) {
  const base = terrainUrls(scenario.terrain);
  if (!base) return null;
  if (!metaCache.has(base)) metaCache.set(base, get(`${base}.json`));
  try {
    return await metaCache.get(base);
  } catch (error) {
    metaCache.delete(base);
    throw error;
  }
}

async function showAccess() {
  const config = await get("/web/config.json");
  const form = $("token-form");
  const render = () => {
    if (!config.token_required) $("access").textContent = "no token needed";
    else $("access").textContent = token() ? "token set for this session" : "read-only: writes need the API token";
  };
  form.hidden = !config.token_required;
  if (config.token_required && !token()) $("token-input").focus(); // asked once per session
  form.addEventListener("submit", (event) => {
    event.preventDefault();
    setToken($("token-input").value.trim());
    $("token-input").value = "";
    render();
  });
  render();
}

async function main() {
  let shownTerrain = null;
  const map = new PlanMap($("map"), {
    onCursor: (x, y) => {
      const { lat, lon } = toLatLon(panel.scenario.origin, x, y);
      $("cursor").textContent = `x ${x.toFixed(0)} m, y ${y.toFixed(0)} m · lat ${lat.toFixed(6)}, lon ${lon.toFixed(6)}`;
    },
    onPlace: (which, x, y) => panel.place(which, x, y),
    onThreatDrawn: (x, y, radius) => panel.addThreat(x, y, radius),
    onThreatSelect: (index) => panel.select(index),
    onTool: (tool) => {
      for (const button of document.querySelectorAll("[data-tool]")) {
        button.setAttribute("aria-pressed", String(button.dataset.tool === tool));
      }
    },
  });
  const loadTerrain = async (scenario) => {
    const base = terrainUrls(scenario.terrain);
    if (!base) {
      notify("this scenario's terrain cannot be drawn (inline or synthetic): upload it as a DEM file to see it");
      return;
    }
    if (base === shownTerrain) return;
    const meta = await terrainMeta(scenario);
    shownTerrain = base;
    await map.setTerrain(`${base}.png`, meta);
    $("terrain-source").value = scenario.terrain.builtin ? "builtin" : "stored";
    $("stored-row").hidden = !scenario.terrain.id;
    if (scenario.terrain.id) $("terrain-id").value = scenario.terrain.id;
  };
  const panel = new ScenarioPanel($("scenario-fields"), $("threat-list"), (scenario) => {
    map.drawScenario(scenario, panel ? panel.selected : -1);
  });
  const planner = new Planner({
    map,
    panel,
    terrainMeta,
    notify,
    onPlanShown: () => {},
  });
  panel.changed();

  const useStoredTerrain = async (id, summary) => {
    const scenario = panel.scenario;
    scenario.terrain = { id };
    if (summary) {
      const w = (summary.cols - 1) * summary.cell_x_m;
      const h = (summary.rows - 1) * summary.cell_y_m;
      scenario.start = { ...scenario.start, x_m: Math.round(w * 0.1), y_m: Math.round(h * 0.1) };
      scenario.goal = { ...scenario.goal, x_m: Math.round(w * 0.9), y_m: Math.round(h * 0.9) };
      scenario.threats = [];
    }
    await loadTerrain(scenario);
    panel.changed();
  };

  $("terrain-source").addEventListener("change", act(async () => {
    const builtin = $("terrain-source").value === "builtin";
    $("stored-row").hidden = builtin;
    if (builtin) {
      panel.scenario.terrain = { builtin: "jacksboro" };
      await loadTerrain(panel.scenario);
      panel.changed();
    }
  }));
  $("terrain-load").addEventListener("click", act(async () => {
    const id = $("terrain-id").value.trim();
    if (!id) throw new Error("terrain id: type the id of a stored terrain");
    const summary = await get(`/v1/terrains/${encodeURIComponent(id)}`);
    await useStoredTerrain(id, summary);
  }));
  $("dem-upload").addEventListener("click", act(async () => {
    const file = $("dem-file").files[0];
    if (!file) throw new Error("file: choose a DEM file to upload");
    const form = new FormData();
    form.append("file", file);
    if ($("dem-cell").value) form.append("cell_size_m", $("dem-cell").value);
    const summary = await request("POST", "/v1/terrains", { form });
    notify(`terrain ${summary.id} stored: ${summary.rows} x ${summary.cols} cells`, true);
    await useStoredTerrain(summary.id, summary);
  }));
  for (const button of document.querySelectorAll("[data-tool]")) {
    button.addEventListener("click", () => map.setTool(map.tool === button.dataset.tool ? null : button.dataset.tool));
  }
  document.addEventListener("keydown", (event) => {
    if (event.key === "Escape") map.setTool(null);
  });
  $("threat-add").addEventListener("click", () => {
    const centre = map.map.getCenter();
    panel.addThreat(centre.lng, centre.lat, Math.round(map.minRadius() * 10));
  });
  $("scenario-open").addEventListener("change", act(async () => {
    const file = $("scenario-open").files[0];
    if (!file) return;
    await panel.open(file);
    await loadTerrain(panel.scenario);
    panel.changed();
  }));
  $("scenario-save").addEventListener("click", () => panel.save());
  $("plan-start").addEventListener("click", act(() => planner.start()));
  $("plan-cancel").addEventListener("click", act(() => planner.cancel()));

  await Promise.all([showAccess(), loadTerrain(panel.scenario)]);
  document.body.dataset.mapReadyMs = String(Math.round(performance.now()));
  document.body.dataset.ready = "map";
  const vehicles = new Vehicles({
    container: $("vehicles"),
    map,
    origin: () => panel.scenario.origin,
    scenario: () => panel.scenario,
    currentPlan: () => planner.current,
    notify,
  });
  await Promise.all([planner.refreshList(), vehicles.start()]);
  document.body.dataset.ready = "all";
}

function whenLeaflet() {
  if (window.L) return main();
  return new Promise((resolve) => window.addEventListener("load", resolve, { once: true })).then(main);
}

whenLeaflet().catch((error) => notify(error.message));
