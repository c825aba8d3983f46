/* rockcat report: sortable tables and the scene list's filter and pages.
   Plain JavaScript, no library, works from file:// (the scene list's data is a
   script, window.ROCKCAT_SCENES, not a fetch). */
(function () {
  "use strict";

  function cellValue(td) {
    var v = td.getAttribute("data-v");
    if (v === null) v = td.textContent.trim();
    var n = parseFloat(v);
    return (v !== "" && !isNaN(n) && /^-?[0-9.eE+-]+$/.test(v)) ? n : v.toLowerCase();
  }

  function compare(a, b) {
    if (a === b) return 0;
    if (a === "" || a === "\u2014") return 1;
    if (b === "" || b === "\u2014") return -1;
    if (typeof a === "number" && typeof b === "number") return a - b;
    return String(a) < String(b) ? -1 : 1;
  }

  function makeSortable(table) {
    var heads = table.tHead ? table.tHead.rows[0].cells : [];
    Array.prototype.forEach.call(heads, function (th, col) {
      th.addEventListener("click", function () {
        var asc = th.getAttribute("aria-sort") !== "ascending";
        Array.prototype.forEach.call(heads, function (h) { h.removeAttribute("aria-sort"); });
        th.setAttribute("aria-sort", asc ? "ascending" : "descending");
        var body = table.tBodies[0];
        var rows = Array.prototype.slice.call(body.rows);
        rows.sort(function (r1, r2) {
          var c = compare(cellValue(r1.cells[col]), cellValue(r2.cells[col]));
          return asc ? c : -c;
        });
        rows.forEach(function (r) { body.appendChild(r); });
      });
    });
  }

  function text(v) { return v === null || v === undefined ? "" : String(v); }

  function sceneList(root) {
    var data = window.ROCKCAT_SCENES;
    if (!data) { root.textContent = "scene data missing (data/scenes.js)"; return; }
    var cols = data.columns, rows = data.rows, idx = {};
    cols.forEach(function (c, i) { idx[c] = i; });
    var form = document.getElementById("scene-filters");
    var body = document.querySelector("#scene-table tbody");
    var count = document.getElementById("scene-count");
    var pageLabel = document.getElementById("scene-page");
    var size = parseInt(root.getAttribute("data-page-size") || "100", 10);
    var page = 0, shown = rows;

    ["mission", "source_kind", "status"].forEach(function (name) {
      var sel = form.elements[name], seen = {};
      rows.forEach(function (r) { seen[text(r[idx[name]])] = true; });
      Object.keys(seen).sort().forEach(function (v) {
        if (v === "") return;
        var o = document.createElement("option"); o.value = v; o.textContent = v; sel.appendChild(o);
      });
    });
    var params = new URLSearchParams(window.location.search);
    params.forEach(function (v, k) { if (form.elements[k]) form.elements[k].value = v; });

    function matches(r) {
      var f = form.elements;
      if (f.mission.value && text(r[idx.mission]) !== f.mission.value) return false;
      if (f.source_kind.value && text(r[idx.source_kind]) !== f.source_kind.value) return false;
      if (f.status.value && text(r[idx.status]) !== f.status.value) return false;
      var sol = r[idx.sol];
      if (f.sol_min.value !== "" && !(sol !== null && sol >= parseFloat(f.sol_min.value))) return false;
      if (f.sol_max.value !== "" && !(sol !== null && sol <= parseFloat(f.sol_max.value))) return false;
      if (f.site.value !== "" && text(r[idx.site]) !== f.site.value.trim()) return false;
      var q = f.q.value.trim().toLowerCase();
      if (q && text(r[idx.scene_id]).toLowerCase().indexOf(q) < 0) return false;
      return true;
    }

    function cell(tr, value, cls) {
      var td = document.createElement("td");
      td.textContent = text(value);
      if (cls) td.className = cls;
      tr.appendChild(td);
      return td;
    }

    function draw() {
      body.textContent = "";
      var pages = Math.max(1, Math.ceil(shown.length / size));
      page = Math.min(page, pages - 1);
      shown.slice(page * size, (page + 1) * size).forEach(function (r) {
        var tr = document.createElement("tr");
        var td = document.createElement("td"), a = document.createElement("a");
        a.href = "scene/" + r[idx.key] + ".html"; a.textContent = r[idx.scene_id]; td.appendChild(a); tr.appendChild(td);
        cell(tr, r[idx.source_kind]); cell(tr, r[idx.mission]); cell(tr, r[idx.sol], "num"); cell(tr, r[idx.site], "num");
        cell(tr, r[idx.status], "status-" + r[idx.status]); cell(tr, r[idx.n_rocks], "num");
        cell(tr, r[idx.acquired_at]); cell(tr, r[idx.error_stage]);
        body.appendChild(tr);
      });
      count.textContent = shown.length + " of " + rows.length + " scenes";
      pageLabel.textContent = "page " + (page + 1) + " of " + pages;
    }

    function apply() { shown = rows.filter(matches); page = 0; draw(); }
    form.addEventListener("input", apply);
    form.addEventListener("submit", function (e) { e.preventDefault(); apply(); });
    document.getElementById("scene-prev").addEventListener("click", function () { if (page > 0) { page--; draw(); } });
    document.getElementById("scene-next").addEventListener("click", function () {
      if ((page + 1) * size < shown.length) { page++; draw(); }
    });
    apply();
  }

  document.addEventListener("DOMContentLoaded", function () {
    Array.prototype.forEach.call(document.querySelectorAll("table.sortable"), makeSortable);
    var list = document.getElementById("scene-list");
    if (list) sceneList(list);
  });
})();
