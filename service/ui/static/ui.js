/* The pages' plain JavaScript: curves drawn with uPlot from the JSON blocks the server renders,
   live job progress (polling /ui/jobs/progress), pages that refresh while work runs, and the
   measurement drop zone. Colours: the Okabe-Ito palette (colour-blind safe). */
(function () {
  "use strict";

  var OKABE_ITO = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000"];
  var DASHES = [[], [6, 3], [2, 2], [8, 3, 2, 3]];
  var BAND_FILL = {
    stage: ["rgba(86,180,233,0.10)", "rgba(230,159,0,0.10)"],
    failure: ["rgba(213,94,0,0.22)", "rgba(213,94,0,0.22)"]
  };

  function bandsPlugin(bands) {
    return {
      hooks: {
        drawClear: [function (u) {
          var ctx = u.ctx;
          var top = u.bbox.top, height = u.bbox.height;
          var stageIndex = 0;
          ctx.save();
          bands.forEach(function (b) {
            if (b.start_us === null || b.start_us === undefined) { return; }
            var xMin = u.scales.x.min, xMax = u.scales.x.max;
            var end = (b.end_us === null || b.end_us === undefined) ? xMax : b.end_us;
            var s = Math.max(b.start_us, xMin), e = Math.min(end, xMax);
            if (!(e > s)) { return; }
            var x0 = u.valToPos(s, "x", true), x1 = u.valToPos(e, "x", true);
            var fills = BAND_FILL[b.kind] || BAND_FILL.stage;
            ctx.fillStyle = fills[b.kind === "stage" ? (stageIndex++ % 2) : 0];
            ctx.fillRect(x0, top, x1 - x0, height);
          });
          ctx.restore();
        }],
        draw: [function (u) {
          var ctx = u.ctx;
          var pxr = window.devicePixelRatio || 1;
          ctx.save();
          ctx.font = (11 * pxr) + "px system-ui, sans-serif";
          ctx.textBaseline = "top";
          var failureRow = 0;
          bands.forEach(function (b) {
            var xMin = u.scales.x.min, xMax = u.scales.x.max;
            var end = (b.end_us === null || b.end_us === undefined) ? xMax : b.end_us;
            var s = Math.max(b.start_us, xMin), e = Math.min(end, xMax);
            if (!(e > s)) { return; }
            var x0 = u.valToPos(s, "x", true), x1 = u.valToPos(e, "x", true);
            var text = b.kind === "stage" ? b.label.replace(/^stage /, "") : b.label;
            if (ctx.measureText(text).width + 6 * pxr > x1 - x0) { return; }
            var y = u.bbox.top + 2 * pxr;
            if (b.kind === "failure") {
              y += (14 + 13 * (failureRow++ % 3)) * pxr;
              ctx.fillStyle = "#8a3200";
            } else {
              ctx.fillStyle = "#333333";
            }
            ctx.fillText(text, x0 + 3 * pxr, y);
          });
          ctx.restore();
        }]
      }
    };
  }

  function drawPlot(holder, spec) {
    var width = Math.max(320, Math.min(holder.clientWidth || 720, 900));
    var xLabels = spec.x_labels || null;
    var series = [{ label: spec.x_label || "t [us]" }];
    spec.series.forEach(function (s, i) {
      series.push({
        label: s.label,
        stroke: s.kind === "test" ? "#000000" : OKABE_ITO[i % OKABE_ITO.length],
        width: 2,
        dash: s.kind === "test" ? [6, 3] : DASHES[i % DASHES.length],
        points: { show: !!spec.points, size: 7 },
        spanGaps: false
      });
    });
    var xAxis = { label: spec.x_label || "time [us]", stroke: "#222" };
    if (xLabels) {
      xAxis.values = function (u, splits) {
        return splits.map(function (v) { return xLabels[String(v)] || ""; });
      };
      xAxis.size = 60;
    }
    var opts = {
      title: spec.title,
      width: width,
      height: spec.height || 260,
      series: series,
      scales: { x: { time: false } },
      axes: [xAxis, { label: spec.y_label, stroke: "#222", size: 60 }],
      legend: { show: true },
      cursor: { focus: { prox: 16 } },
      plugins: [bandsPlugin(spec.bands || [])]
    };
    if (xLabels) {
      opts.axes[0].splits = function () { return spec.x_us; };
    }
    if (spec.x_pad) {
      var lo = Math.min.apply(null, spec.x_us) - spec.x_pad;
      var hi = Math.max.apply(null, spec.x_us) + spec.x_pad;
      opts.scales.x.range = function () { return [lo, hi]; };
    }
    var data = [spec.x_us].concat(spec.series.map(function (s) { return s.values; }));
    holder.innerHTML = "";
    /* global uPlot */
    return new uPlot(opts, data, holder);
  }

  function drawPlots() {
    document.querySelectorAll("script.plot-data").forEach(function (node) {
      var holder = document.getElementById(node.dataset.target);
      if (!holder || typeof uPlot === "undefined") { return; }
      try {
        drawPlot(holder, JSON.parse(node.textContent));
        holder.setAttribute("data-drawn", "true");
      } catch (err) {
        holder.textContent = "This plot could not be drawn: " + err;
      }
    });
  }

  function pollJobs() {
    var rows = document.querySelectorAll("[data-job-poll]");
    var ids = [];
    rows.forEach(function (r) { ids.push(r.getAttribute("data-job-poll")); });
    if (!ids.length) { return; }
    fetch("/ui/jobs/progress?ids=" + encodeURIComponent(ids.join(",")), {
      credentials: "same-origin", headers: { Accept: "application/json" }
    }).then(function (r) {
      if (r.status === 429) { return { items: [] }; }
      if (!r.ok) { throw new Error("HTTP " + r.status); }
      return r.json();
    }).then(function (body) {
      var reload = false;
      body.items.forEach(function (job) {
        document.querySelectorAll('[data-job-poll="' + job.id + '"]').forEach(function (el) {
          var status = el.querySelector(".job-status");
          var bar = el.querySelector("progress");
          var stage = el.querySelector(".job-stage");
          if (status) { status.textContent = job.status; status.className = "job-status status-" + job.status; }
          if (bar) { bar.value = job.progress; bar.textContent = Math.round(100 * job.progress) + " %"; }
          if (stage) { stage.textContent = job.stage || ""; }
          if (job.status !== "queued" && job.status !== "running") {
            el.removeAttribute("data-job-poll");
            if (el.hasAttribute("data-reload-when-done")) { reload = true; }
          }
        });
      });
      if (reload) { window.location.reload(); return; }
      window.setTimeout(pollJobs, 1000);
    }).catch(function () { window.setTimeout(pollJobs, 3000); });
  }

  function refreshWhileRunning() {
    var marker = document.querySelector("[data-refresh-seconds]");
    if (!marker) { return; }
    var seconds = parseFloat(marker.getAttribute("data-refresh-seconds")) || 2;
    window.setTimeout(function () { window.location.reload(); }, seconds * 1000);
  }

  function dropZones() {
    document.querySelectorAll(".drop-zone").forEach(function (zone) {
      var input = zone.querySelector('input[type="file"]');
      var shown = zone.querySelector(".drop-file");
      function show() {
        if (shown) { shown.textContent = input.files.length ? input.files[0].name : "no file chosen"; }
      }
      input.addEventListener("change", show);
      ["dragenter", "dragover"].forEach(function (name) {
        zone.addEventListener(name, function (e) { e.preventDefault(); zone.classList.add("dragging"); });
      });
      ["dragleave", "drop"].forEach(function (name) {
        zone.addEventListener(name, function (e) { e.preventDefault(); zone.classList.remove("dragging"); });
      });
      zone.addEventListener("drop", function (e) {
        if (e.dataTransfer && e.dataTransfer.files.length) {
          input.files = e.dataTransfer.files;
          show();
        }
      });
    });
  }

  function effectToggles() {
    document.querySelectorAll("input[data-effect-toggle]").forEach(function (box) {
      var params = document.getElementById(box.getAttribute("data-effect-toggle"));
      function sync() { if (params) { params.hidden = !box.checked; } }
      box.addEventListener("change", sync);
      sync();
    });
  }

  document.addEventListener("DOMContentLoaded", function () {
    drawPlots();
    pollJobs();
    refreshWhileRunning();
    dropZones();
    effectToggles();
  });
})();
