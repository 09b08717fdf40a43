// The scoutgcs map page: draws the flight data inlined as JSON in #scoutgcs-data.
// Offline by design: Leaflet is inlined, overlays are data URLs, a base map only with --tiles.
(function () {
  "use strict";
  var t0 = performance.now();
  var data = JSON.parse(document.getElementById("scoutgcs-data").textContent);
  var map = L.map("map", { preferCanvas: false, zoomSnap: 0.25 });
  var overlays = {};
  var bounds = L.latLngBounds([]);
  var fmt = function (v, digits) {
    return v === null || v === undefined ? "-" : Number(v).toFixed(digits === undefined ? 1 : digits);
  };
  var escapeHtml = function (s) {
    return String(s).replace(/[&<>"']/g, function (c) {
      return { "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" }[c];
    });
  };

  if (data.tiles) {
    L.tileLayer(data.tiles, { maxZoom: 22, attribution: escapeHtml(data.tiles_attribution || "") })
      .addTo(map);
  }

  (data.rasters || []).forEach(function (r) {
    var layer = L.imageOverlay(r.url, r.bounds, { opacity: r.opacity || 0.85 });
    layer.addTo(map);
    overlays[r.name] = layer;
    bounds.extend(r.bounds);
  });

  if ((data.fence || []).length || (data.circles || []).length) {
    var fence = L.layerGroup();
    (data.fence || []).forEach(function (f) {
      L.polygon(f.vertices, {
        color: f.inclusion ? "#2e7d32" : "#c62828",
        weight: 2, dashArray: "6 4", fill: !f.inclusion, fillOpacity: 0.15,
      }).bindTooltip(f.inclusion ? "geofence: keep inside" : "geofence: keep out").addTo(fence);
      f.vertices.forEach(function (v) { bounds.extend(v); });
    });
    (data.circles || []).forEach(function (c) {
      L.circle(c.center, { radius: c.radius_m, color: c.inclusion ? "#2e7d32" : "#c62828",
        weight: 2, dashArray: "6 4", fill: !c.inclusion })
        .bindTooltip(c.inclusion ? "geofence circle: keep inside" : "geofence circle: keep out")
        .addTo(fence);
    });
    fence.addTo(map);
    overlays["geofence"] = fence;
  }
  if ((data.rally || []).length) {
    var rally = L.layerGroup();
    data.rally.forEach(function (r, k) {
      L.circleMarker([r.lat, r.lon], { radius: 6, color: "#6a1b9a", fillColor: "#ce93d8",
        fillOpacity: 0.9, className: "rally-marker" })
        .bindPopup("<b>rally point " + (k + 1) + "</b><br>" + fmt(r.alt) + " m " + escapeHtml(r.frame))
        .addTo(rally);
      bounds.extend([r.lat, r.lon]);
    });
    rally.addTo(map);
    overlays["rally points"] = rally;
  }
  (data.areas || []).forEach(function (a) {
    var layer = L.layerGroup();
    a.polygons.forEach(function (poly) {
      L.polygon(poly, { color: a.color || "#0277bd", weight: 1.5, fillOpacity: a.fill || 0.08 })
        .bindTooltip(escapeHtml(a.name)).addTo(layer);
      poly.forEach(function (ring) { ring.forEach(function (v) { bounds.extend(v); }); });
    });
    layer.addTo(map);
    overlays[a.name] = layer;
  });

  if ((data.sites || []).length) {
    var sites = L.layerGroup();
    data.sites.forEach(function (x) {
      L.marker([x.lat, x.lon], { icon: L.divIcon({ className: "site-label", html: escapeHtml(x.label),
        iconSize: null }) }).bindTooltip(escapeHtml(x.label)).addTo(sites);
      bounds.extend([x.lat, x.lon]);
    });
    sites.addTo(map);
    overlays["sites (numbered as in the summary)"] = sites;
  }

  // Height above ground -> colour, on a fixed 5-stop ramp (purple low, yellow high).
  var RAMP = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
  var rampColor = function (t) {
    t = Math.max(0, Math.min(1, t));
    var x = t * (RAMP.length - 1), i = Math.min(Math.floor(x), RAMP.length - 2), f = x - i;
    var c = RAMP[i].map(function (a, k) { return Math.round(a + f * (RAMP[i + 1][k] - a)); });
    return "rgb(" + c.join(",") + ")";
  };

  var hoverMarker = L.circleMarker([0, 0], { radius: 7, color: "#000", weight: 2,
    fillColor: "#fff", fillOpacity: 1, interactive: false });
  var flights = data.flights || [];
  // Legs are many (a survey has thousands): they go on one canvas; markers stay SVG elements.
  var legRenderer = L.canvas({ padding: 0.5 });
  var markerRenderer = L.canvas({ padding: 0.5, tolerance: 3 });

  var RAMP_BINS = 32;
  var markers = [];
  flights.forEach(function (fl, fi) {
    var group = L.layerGroup();
    var line = fl.line;
    var lls = line.map(function (p) { return [p.lat, p.lon]; });
    var hmin = fl.color_range ? fl.color_range[0] : 0, hmax = fl.color_range ? fl.color_range[1] : 1;
    var binOf = function (k) {
      var a = line[k].color_value, b = line[k + 1].color_value;
      if (a === null || b === null) { return -1; }
      var t = (0.5 * (a + b) - hmin) / Math.max(hmax - hmin, 1e-6);
      return Math.round(Math.max(0, Math.min(1, t)) * (RAMP_BINS - 1));
    };
    L.polyline(lls, { color: fl.color, weight: 9, opacity: 0.25, interactive: false,
      renderer: legRenderer }).addTo(group);
    // Consecutive legs of one colour are one polyline: a survey of thousands of legs stays light.
    for (var k = 0; k + 1 < line.length;) {
      var bin = binOf(k), run = [lls[k]];
      while (k + 1 < line.length && binOf(k) === bin) { run.push(lls[k + 1]); k++; }
      L.polyline(run, { color: bin < 0 ? fl.color : rampColor(bin / (RAMP_BINS - 1)), weight: 4,
        opacity: 0.95, interactive: false, renderer: legRenderer }).addTo(group);
    }
    lls.forEach(function (ll) { bounds.extend(ll); });
    // One wide, invisible line takes the hover and marks the profile at the nearest point.
    var hover = L.polyline(lls, { weight: 14, opacity: 0, renderer: legRenderer });
    hover.on("mousemove", function (e) { markProfileAt(fi, nearestDistance(fl, e.latlng)); });
    hover.addTo(group);
    var own = [];
    fl.items.forEach(function (it) {
      var marker = L.circleMarker([it.lat, it.lon], { radius: 5, color: fl.color, weight: 2,
        fillColor: "#ffffff", fillOpacity: 1, renderer: markerRenderer });
      var rows = [
        "<b>" + escapeHtml(fl.label) + "</b>",
        "item " + it.seq + ": " + escapeHtml(it.command),
        "altitude " + fmt(it.alt) + " m " + escapeHtml(it.frame),
      ];
      if (it.amsl !== null) { rows.push(fmt(it.amsl) + " m AMSL"); }
      rows.push("height above ground: " + (it.agl === null ? "unknown (no ground model)" : fmt(it.agl) + " m"));
      marker.bindPopup(rows.join("<br>"));
      marker.addTo(group);
      own.push(marker);
    });
    if (fl.home) {
      L.circleMarker([fl.home.lat, fl.home.lon], { radius: 7, color: "#000", fillColor: fl.color,
        fillOpacity: 1, renderer: markerRenderer })
        .bindPopup("<b>home of " + escapeHtml(fl.label) + "</b><br>" + fmt(fl.home.amsl) + " m AMSL")
        .addTo(group);
    }
    markers.push(own);
    group.addTo(map);
    overlays[fl.label] = group;
  });

  var ranged = flights.filter(function (f) { return f.color_range; });
  if (ranged.length) {
    var legend = L.control({ position: "bottomleft" });
    legend.onAdd = function () {
      var div = L.DomUtil.create("div", "height-legend");
      var r = ranged[0].color_range;
      var stops = RAMP.map(function (c, i) {
        return "rgb(" + c.join(",") + ") " + (100 * i / (RAMP.length - 1)) + "%";
      });
      div.innerHTML = "flight colour: " + escapeHtml(ranged[0].color_by) + "<br>" +
        "<span class='bar' style='background:linear-gradient(to right," + stops.join(",") +
        ")'></span><br><span>" + fmt(r[0]) + " m</span><span style='float:right'>" +
        fmt(r[1]) + " m</span>";
      return div;
    };
    legend.addTo(map);
  }

  if (bounds.isValid()) { map.fitBounds(bounds.pad(0.05)); } else { map.setView([0, 0], 2); }
  L.control.layers(null, overlays, { collapsed: false }).addTo(map);
  L.control.scale({ imperial: false }).addTo(map);

  // ----- altitude profile (SVG), linked to the map -----
  var svgNS = "http://www.w3.org/2000/svg";
  var profile = document.getElementById("profile");
  var select = document.getElementById("profile-flight");
  var W = 1000, H = 260, PAD = { l: 56, r: 12, t: 12, b: 34 };
  flights.forEach(function (fl, fi) {
    var o = document.createElement("option");
    o.value = fi; o.textContent = fl.label;
    select.appendChild(o);
  });
  var current = 0, scale = null, cursor = null;

  function el(name, attrs, parent) {
    var e = document.createElementNS(svgNS, name);
    Object.keys(attrs).forEach(function (k) { e.setAttribute(k, attrs[k]); });
    if (parent) { parent.appendChild(e); }
    return e;
  }
  function series(p, key) { return p[key] || null; }
  function drawProfile(fi) {
    current = fi;
    while (profile.firstChild) { profile.removeChild(profile.firstChild); }
    var fl = flights[fi];
    if (!fl || !fl.profile || !fl.profile.dist_m.length) {
      el("text", { x: 20, y: 40, class: "note" }, profile).textContent = "no profile";
      return;
    }
    var p = fl.profile, d = p.dist_m;
    var keys = ["flight_m", "ground_m", "surface_m", "floor_m", "ceiling_m"];
    var lo = Infinity, hi = -Infinity;
    keys.forEach(function (k) {
      (series(p, k) || []).forEach(function (v) { if (v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); } });
    });
    if (!isFinite(lo)) { lo = 0; hi = 1; }
    var span = Math.max(hi - lo, 1);
    lo -= 0.05 * span; hi += 0.05 * span;
    var dmax = Math.max(d[d.length - 1], 1);
    var sx = function (x) { return PAD.l + (W - PAD.l - PAD.r) * x / dmax; };
    var sy = function (y) { return H - PAD.b - (H - PAD.t - PAD.b) * (y - lo) / (hi - lo); };
    scale = { sx: sx, dmax: dmax };
    var path = function (vals) {
      var out = "", pen = false;
      for (var i = 0; i < d.length; i++) {
        if (vals[i] === null) { pen = false; continue; }
        out += (pen ? "L" : "M") + sx(d[i]).toFixed(1) + "," + sy(vals[i]).toFixed(1);
        pen = true;
      }
      return out;
    };
    for (var t = 0; t <= 4; t++) {
      var yv = lo + (hi - lo) * t / 4;
      el("line", { x1: PAD.l, x2: W - PAD.r, y1: sy(yv), y2: sy(yv), class: "grid" }, profile);
      el("text", { x: PAD.l - 6, y: sy(yv) + 4, class: "tick", "text-anchor": "end" }, profile)
        .textContent = yv.toFixed(0);
    }
    for (var u = 0; u <= 5; u++) {
      var xv = dmax * u / 5;
      el("text", { x: sx(xv), y: H - PAD.b + 16, class: "tick", "text-anchor": "middle" }, profile)
        .textContent = (xv >= 2000 ? (xv / 1000).toFixed(1) + " km" : xv.toFixed(0) + " m");
    }
    el("text", { x: 14, y: PAD.t + 8, class: "axis", transform: "rotate(-90 14 " + (PAD.t + 8) + ")",
      "text-anchor": "end" }, profile).textContent = "altitude, m " + p.datum;
    var styles = { surface_m: "surface", ground_m: "ground", floor_m: "floor", ceiling_m: "ceiling",
      flight_m: "flight" };
    ["surface_m", "ground_m", "floor_m", "ceiling_m", "flight_m"].forEach(function (k) {
      var vals = series(p, k);
      if (vals) { el("path", { d: path(vals), class: "series " + styles[k], "data-series": k }, profile); }
    });
    cursor = el("line", { x1: 0, x2: 0, y1: PAD.t, y2: H - PAD.b, class: "cursor", visibility: "hidden" }, profile);
    var hit = el("rect", { x: PAD.l, y: PAD.t, width: W - PAD.l - PAD.r, height: H - PAD.t - PAD.b,
      class: "hit" }, profile);
    hit.addEventListener("mousemove", function (e) {
      var box = profile.getBoundingClientRect();
      var x = (e.clientX - box.left) * W / box.width;
      var dist = Math.max(0, Math.min(dmax, (x - PAD.l) * dmax / (W - PAD.l - PAD.r)));
      markProfileAt(current, dist);
      markMapAt(current, dist);
    });
    hit.addEventListener("mouseleave", function () {
      cursor.setAttribute("visibility", "hidden");
      map.removeLayer(hoverMarker);
    });
  }
  function markProfileAt(fi, dist) {
    if (fi !== current) { select.value = fi; drawProfile(fi); }
    if (!scale || !cursor) { return; }
    var x = scale.sx(dist);
    cursor.setAttribute("x1", x); cursor.setAttribute("x2", x);
    cursor.setAttribute("visibility", "visible");
    document.getElementById("profile-readout").textContent =
      flights[fi].label + ": " + fmt(dist, 0) + " m along the flight";
  }
  function pointAt(fl, dist) {
    var line = fl.line;
    for (var k = 0; k + 1 < line.length; k++) {
      var a = line[k], b = line[k + 1];
      if (dist <= b.dist_m || k + 2 === line.length) {
        var f = b.dist_m > a.dist_m ? Math.max(0, Math.min(1, (dist - a.dist_m) / (b.dist_m - a.dist_m))) : 0;
        return [a.lat + f * (b.lat - a.lat), a.lon + f * (b.lon - a.lon)];
      }
    }
    return line.length ? [line[0].lat, line[0].lon] : null;
  }
  function markMapAt(fi, dist) {
    var ll = pointAt(flights[fi], dist);
    if (!ll) { return; }
    hoverMarker.setLatLng(ll);
    if (!map.hasLayer(hoverMarker)) { hoverMarker.addTo(map); }
  }
  function nearestDistance(fl, latlng) {
    var pp = map.latLngToLayerPoint(latlng), best = Infinity, at = 0;
    for (var k = 0; k + 1 < fl.line.length; k++) {
      var a = fl.line[k], b = fl.line[k + 1];
      var pa = map.latLngToLayerPoint([a.lat, a.lon]), pb = map.latLngToLayerPoint([b.lat, b.lon]);
      var vx = pb.x - pa.x, vy = pb.y - pa.y, len2 = vx * vx + vy * vy;
      var f = len2 > 0 ? Math.max(0, Math.min(1, ((pp.x - pa.x) * vx + (pp.y - pa.y) * vy) / len2)) : 0;
      var dx = pa.x + f * vx - pp.x, dy = pa.y + f * vy - pp.y, d2 = dx * dx + dy * dy;
      if (d2 < best) { best = d2; at = a.dist_m + f * (b.dist_m - a.dist_m); }
    }
    return at;
  }
  // Where each item marker is on screen now, for tests and for anyone scripting the page.
  function markerPoints(fi) {
    return markers[fi].filter(function (m) { return map.hasLayer(m); }).map(function (m) {
      var p = map.latLngToContainerPoint(m.getLatLng());
      return [p.x, p.y];
    });
  }
  // The legend names only what this page's profiles draw.
  var drawn = {};
  flights.forEach(function (fl) {
    ["flight_m", "ground_m", "surface_m", "floor_m", "ceiling_m"].forEach(function (k) {
      if (fl.profile && fl.profile[k]) { drawn[k] = true; }
    });
  });
  Array.prototype.forEach.call(document.querySelectorAll(".legend [data-series]"), function (e) {
    e.style.display = drawn[e.getAttribute("data-series")] ? "" : "none";
  });
  select.addEventListener("change", function () { drawProfile(Number(select.value)); });
  profile.setAttribute("viewBox", "0 0 " + W + " " + H);
  drawProfile(0);
  window.scoutgcsPage = {
    map: map, overlays: overlays, flights: flights, markerPoints: markerPoints,
    markersShown: function () {
      return markers.reduce(function (n, own) {
        return n + own.filter(function (m) { return map.hasLayer(m); }).length;
      }, 0);
    },
    drawMs: performance.now() - t0, ready: true,
  };
})();
