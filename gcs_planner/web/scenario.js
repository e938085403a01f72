// The scenario being edited: its side-panel fields (every number), the threat list, and
// opening / saving scenario JSON files. Fields the page does not show are kept as they are.

const FIELDS = [
  ["name", "Name", "text"],
  ["origin.lat_deg", "Origin latitude (°)"],
  ["origin.lon_deg", "Origin longitude (°)"],
  ["start.x_m", "Start x (m)"],
  ["start.y_m", "Start y (m)"],
  ["start.agl_m", "Start height AGL (m)"],
  ["goal.x_m", "Goal x (m)"],
  ["goal.y_m", "Goal y (m)"],
  ["goal.agl_m", "Goal height AGL (m)"],
  ["uav.min_agl_m", "AGL band min (m)"],
  ["uav.max_agl_m", "AGL band max (m)"],
  ["uav.diameter_m", "UAV diameter (m)"],
  ["uav.danger_margin_m", "Danger margin (m)"],
  ["weights.length", "Weight: length"],
  ["weights.threat", "Weight: threat"],
  ["weights.altitude", "Weight: altitude"],
  ["weights.smoothness", "Weight: smoothness"],
];
const THREAT_FIELDS = [
  ["x_m", "x (m)"],
  ["y_m", "y (m)"],
  ["radius_m", "radius (m)"],
  ["top_m", "top AMSL (m, empty: none)"],
];

export function defaultScenario() {
  return {
    version: 1,
    name: "web-scenario",
    origin: { lat_deg: 36.44625, lon_deg: -84.41375 },
    terrain: { builtin: "jacksboro" },
    start: { x_m: 21500, y_m: 2500, agl_m: 120 },
    goal: { x_m: 27500, y_m: 21000, agl_m: 120 },
    threats: [],
    uav: { diameter_m: 2, danger_margin_m: 150, min_agl_m: 60, max_agl_m: 350 },
    weights: { length: 1, threat: 1, altitude: 1, smoothness: 1 },
  };
}

function getPath(object, path) {
  return path.split(".").reduce((value, key) => (value == null ? undefined : value[key]), object);
}

function setPath(object, path, value) {
  const keys = path.split(".");
  let target = object;
  for (const key of keys.slice(0, -1)) target = target[key] ??= {};
  target[keys.at(-1)] = value;
}

function numberOrNull(text) {
  return text.trim() === "" ? null : Number(text);
}

export class ScenarioPanel {
  constructor(fieldsElement, threatsElement, onChange) {
    this.fieldsElement = fieldsElement;
    this.threatsElement = threatsElement;
    this.onChange = onChange;
    this.scenario = defaultScenario();
    this.selected = -1;
    this.buildFields();
  }

  buildFields() {
    this.inputs = {};
    for (const [path, text, type] of FIELDS) {
      const id = `f-${path.replace(/\./g, "-")}`;
      const label = document.createElement("label");
      label.htmlFor = id;
      label.textContent = text;
      const input = document.createElement("input");
      input.id = id;
      input.type = type || "number";
      if (input.type === "number") input.step = "any";
      input.addEventListener("change", () => {
        setPath(this.scenario, path, input.type === "number" ? numberOrNull(input.value) : input.value);
        this.changed();
      });
      this.inputs[path] = input;
      this.fieldsElement.append(label, input);
    }
  }

  set(scenario) {
    this.scenario = scenario;
    this.scenario.threats ??= [];
    this.selected = -1;
    this.changed();
  }

  changed() {
    for (const [path, input] of Object.entries(this.inputs)) {
      const value = getPath(this.scenario, path);
      if (document.activeElement !== input) input.value = value ?? "";
    }
    this.renderThreats();
    this.onChange(this.scenario);
  }

  place(which, x, y) {
    const previous = this.scenario[which] || { agl_m: 120 };
    this.scenario[which] = { ...previous, x_m: Math.round(x), y_m: Math.round(y) };
    this.changed();
  }

  addThreat(x, y, radius) {
    this.scenario.threats.push({ x_m: Math.round(x), y_m: Math.round(y), radius_m: radius, top_m: null });
    this.selected = this.scenario.threats.length - 1;
    this.changed();
  }

  select(index) {
    this.selected = index;
    this.changed();
    const first = this.threatsElement.querySelector(`[data-threat="${index}"] input`);
    if (first) first.focus();
  }

  renderThreats() {
    const rows = this.scenario.threats.map((threat, index) => {
      const row = document.createElement("div");
      row.className = index === this.selected ? "threat selected" : "threat";
      row.dataset.threat = String(index);
      row.setAttribute("role", "group");
      row.setAttribute("aria-label", `Threat ${index + 1}`);
      const number = document.createElement("span");
      number.textContent = String(index + 1);
      row.append(number);
      for (const [key, text] of THREAT_FIELDS) {
        const input = document.createElement("input");
        input.type = "number";
        input.step = "any";
        input.value = threat[key] ?? "";
        input.setAttribute("aria-label", `Threat ${index + 1} ${text}`);
        input.title = text;
        input.addEventListener("change", () => {
          threat[key] = key === "top_m" ? numberOrNull(input.value) : Number(input.value);
          this.changed();
        });
        row.append(input);
      }
      const remove = document.createElement("button");
      remove.type = "button";
      remove.textContent = "Delete";
      remove.setAttribute("aria-label", `Delete threat ${index + 1}`);
      remove.addEventListener("click", () => {
        this.scenario.threats.splice(index, 1);
        this.selected = -1;
        this.changed();
      });
      row.append(remove);
      return row;
    });
    this.threatsElement.replaceChildren(...rows);
  }

  async open(file) {
    const scenario = JSON.parse(await file.text());
    if (typeof scenario !== "object" || scenario === null || Array.isArray(scenario)) {
      throw new Error(`${file.name} is not a scenario: a JSON object is expected`);
    }
    this.set(scenario);
  }

  save() {
    const blob = new Blob([JSON.stringify(this.scenario, null, 2) + "\n"], { type: "application/json" });
    const link = document.createElement("a");
    link.href = URL.createObjectURL(blob);
    link.download = `${this.scenario.name || "scenario"}.json`;
    link.click();
    setTimeout(() => URL.revokeObjectURL(link.href), 1000);
  }
}
