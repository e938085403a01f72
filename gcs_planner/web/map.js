// The Leaflet map in the scenario's local metres (L.CRS.Simple: lat = y_m, lng = x_m): the
// terrain image, the scenario (start, goal, threats with their collision and danger zones), the
// live best path, the results and a vehicle's re-plan; the tools place start and goal and draw
// threats (for the scenario, or a threat reported to a flying vehicle).

/* global L */

const ll = (x, y) => L.latLng(y, x);
const COLOURS = ["#ff1744", "#ffea00", "#00e5ff", "#76ff03"]; // bright over the hillshade
const REPLAN_COLOUR = "#d500f9"; // apart from the result colours and the vehicle's black trail
const DRAWS_CIRCLE = new Set(["threat", "report-threat"]);

export class PlanMap {
  constructor(element, handlers) {
    this.handlers = handlers;
    this.tool = null;
    this.map = L.map(element, {
      crs: L.CRS.Simple,
      minZoom: -10,
      maxZoom: 4,
      zoomSnap: 0.25,
      attributionControl: false,
      keyboard: true,
    });
    L.control.scale({ imperial: false, maxWidth: 160 }).addTo(this.map);
    this.terrain = null;
    this.scenarioLayer = L.layerGroup().addTo(this.map);
    this.liveLayer = L.layerGroup().addTo(this.map);
    this.resultLayer = L.layerGroup().addTo(this.map);
    this.draft = null;
    this.onCircle = null; // the "report-threat" tool's receiver of (x, y, radius)
    this.map.on("mousemove", (e) => {
      handlers.onCursor(e.latlng.lng, e.latlng.lat);
      if (this.draft) this.draft.setRadius(Math.max(1, this.map.distance(this.draft.getLatLng(), e.latlng)));
    });
    this.map.on("click", (e) => {
      if (this.tool === "start" || this.tool === "goal") {
        const tool = this.tool;
        this.setTool(null);
        handlers.onPlace(tool, e.latlng.lng, e.latlng.lat);
      }
    });
    this.map.on("mousedown", (e) => {
      if (!DRAWS_CIRCLE.has(this.tool)) return;
      this.draft = L.circle(e.latlng, { radius: 1, color: "#b71c1c", dashArray: "4" }).addTo(this.map);
    });
    this.map.on("mouseup", (e) => {
      if (!this.draft) return;
      const centre = this.draft.getLatLng();
      let radius = this.map.distance(centre, e.latlng);
      this.draft.remove();
      this.draft = null;
      if (radius < this.minRadius()) radius = this.minRadius() * 10;
      const receiver = this.tool === "report-threat" ? this.onCircle : handlers.onThreatDrawn;
      this.setTool(null);
      if (receiver) receiver(centre.lng, centre.lat, Math.round(radius));
    });
  }

  minRadius() {
    return this.meta ? Math.max(this.meta.cell_x_m, this.meta.cell_y_m) : 10;
  }

  setTool(tool) {
    this.tool = tool;
    const container = this.map.getContainer();
    container.classList.toggle("tool-active", tool !== null);
    if (DRAWS_CIRCLE.has(tool)) this.map.dragging.disable();
    else this.map.dragging.enable();
    this.handlers.onTool(tool);
  }

  // the next circle pressed and dragged on the map goes to onCircle(x, y, radius)
  pickCircle(onCircle) {
    this.onCircle = onCircle;
    this.setTool("report-threat");
  }

  setTerrain(imageUrl, meta) {
    const b = meta.bounds_m;
    const bounds = L.latLngBounds(ll(b.x_min, b.y_min), ll(b.x_max, b.y_max));
    if (this.terrain) this.terrain.remove();
    this.meta = meta;
    this.terrain = L.imageOverlay(imageUrl, bounds, { alt: "terrain hillshade" }).addTo(this.map);
    this.terrain.bringToBack();
    this.map.setMaxBounds(bounds.pad(0.5));
    this.map.fitBounds(bounds);
    return new Promise((resolve) => this.terrain.once("load error", resolve));
  }

  drawScenario(scenario, selected) {
    this.scenarioLayer.clearLayers();
    const uav = scenario.uav;
    scenario.threats.forEach((t, index) => {
      const collision = t.radius_m + uav.diameter_m;
      const centre = ll(t.x_m, t.y_m);
      L.circle(centre, {
        radius: collision + uav.danger_margin_m,
        color: "#ef6c00",
        weight: 1,
        dashArray: "5 4",
        fillOpacity: 0.08,
        interactive: false,
      }).addTo(this.scenarioLayer);
      L.circle(centre, {
        radius: collision,
        color: index === selected ? "#ff9100" : "#b71c1c",
        weight: index === selected ? 3 : 2,
        fillOpacity: 0.25,
      })
        .on("click", (e) => {
          L.DomEvent.stopPropagation(e);
          if (!this.tool) this.handlers.onThreatSelect(index);
        })
        .bindTooltip(`threat ${index + 1}`)
        .addTo(this.scenarioLayer);
    });
    for (const [name, point, colour] of [
      ["start", scenario.start, "#1b5e20"],
      ["goal", scenario.goal, "#0d47a1"],
    ]) {
      if (!point) continue;
      L.circleMarker(ll(point.x_m, point.y_m), { radius: 7, color: "#fff", weight: 2, fillColor: colour, fillOpacity: 1 })
        .bindTooltip(name, { permanent: true, direction: "right", className: "map-label" })
        .addTo(this.scenarioLayer);
    }
  }

  drawLivePath(scenario, nodes) {
    this.liveLayer.clearLayers();
    if (!nodes) return;
    const container = this.map.getContainer();
    container.dataset.livePaths = String(Number(container.dataset.livePaths || 0) + 1);
    const points = [ll(scenario.start.x_m, scenario.start.y_m), ...nodes.map(([x, y]) => ll(x, y)), ll(scenario.goal.x_m, scenario.goal.y_m)];
    L.polyline(points, { color: "#ffffff", weight: 2, dashArray: "6 4", className: "live-path" }).addTo(this.liveLayer);
  }

  clearResults() {
    this.resultLayer.clearLayers();
    this.liveLayer.clearLayers();
  }

  // path: [[x, y, ...]], waypoints: [{x, y, seq}]
  drawResult(index, path, waypoints) {
    const colour = COLOURS[index % COLOURS.length];
    L.polyline(path.map(([x, y]) => ll(x, y)), { color: colour, weight: 3, className: "result-path" }).addTo(this.resultLayer);
    for (const w of waypoints) {
      L.circleMarker(ll(w.x, w.y), { radius: 4, color: colour, weight: 2, fillColor: "#fff", fillOpacity: 1, className: "waypoint" })
        .bindTooltip(`WP ${w.seq}`)
        .addTo(this.resultLayer);
    }
    return colour;
  }

  // a vehicle's re-plan: its route (null when none) and the reported threat's collision and
  // danger zones; the container's data-replan-paths counts the re-plan routes drawn
  drawReplan(layerKey, path, threat, uav) {
    if (!this[layerKey]) this[layerKey] = L.layerGroup().addTo(this.map);
    const layer = this[layerKey];
    layer.clearLayers();
    const centre = ll(threat.x_m, threat.y_m);
    const collision = threat.radius_m + uav.diameter_m;
    L.circle(centre, { radius: collision + uav.danger_margin_m, color: REPLAN_COLOUR, weight: 1, dashArray: "5 4", fillOpacity: 0.05, interactive: false }).addTo(layer);
    L.circle(centre, { radius: collision, color: REPLAN_COLOUR, weight: 2, fillOpacity: 0.2, className: "replan-threat", interactive: false }).addTo(layer);
    if (!path) return;
    L.polyline(path.map(([x, y]) => ll(x, y)), { color: REPLAN_COLOUR, weight: 3, className: "replan-path" }).addTo(layer);
    const container = this.map.getContainer();
    container.dataset.replanPaths = String(Number(container.dataset.replanPaths || 0) + 1);
  }

  drawVehicle(layerKey, trail, position, headingDeg) {
    if (!this[layerKey]) this[layerKey] = L.layerGroup().addTo(this.map);
    const layer = this[layerKey];
    layer.clearLayers();
    if (trail.length > 1) L.polyline(trail.map((p) => ll(p.x, p.y)), { color: "#000", weight: 2, className: "vehicle-trail" }).addTo(layer);
    if (position) {
      const icon = L.divIcon({
        className: "vehicle-icon",
        html: `<div style="transform: rotate(${(headingDeg || 0) - 90}deg)">&#x27A4;</div>`,
        iconSize: [26, 26],
      });
      L.marker(ll(position.x, position.y), { icon, keyboard: false }).addTo(layer);
    }
  }
}
