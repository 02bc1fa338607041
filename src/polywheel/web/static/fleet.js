// Fleet table: sort by a column (click its header), filter by train, severity, "due within N days".
(function () {
  "use strict";
  var table = document.getElementById("fleet-table");
  if (!table) { return; }
  var body = table.tBodies[0];
  var heads = Array.prototype.slice.call(table.tHead.rows[0].cells);
  function value(row, i, type) {
    var v = row.cells[i].getAttribute("data-v");
    if (type === "num") { return v === "" ? Infinity : parseFloat(v); }
    return v;
  }
  heads.forEach(function (th, i) {
    th.addEventListener("click", function () {
      var asc = !th.classList.contains("sorted-asc");
      heads.forEach(function (h) { h.classList.remove("sorted-asc", "sorted-desc"); });
      th.classList.add(asc ? "sorted-asc" : "sorted-desc");
      var type = th.getAttribute("data-type");
      var rows = Array.prototype.slice.call(body.rows);
      rows.sort(function (a, b) {
        var x = value(a, i, type), y = value(b, i, type);
        var c = x < y ? -1 : x > y ? 1 : 0;
        return asc ? c : -c;
      });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
  var train = document.getElementById("f-train");
  var severity = document.getElementById("f-severity");
  var due = document.getElementById("f-due");
  var shown = document.getElementById("shown");
  function apply() {
    var t = train.value, s = severity.value, d = due.value === "" ? null : parseFloat(due.value);
    var n = 0;
    Array.prototype.forEach.call(body.rows, function (r) {
      var days = r.getAttribute("data-days");
      var ok = (!t || r.getAttribute("data-train") === t) &&
        (!s || r.getAttribute("data-severity") === s) &&
        (d === null || (days !== "" && parseFloat(days) <= d));
      r.hidden = !ok;
      if (ok) { n += 1; }
    });
    shown.textContent = n + " of " + body.rows.length + " wheel(s) shown";
  }
  [train, severity, due].forEach(function (el) {
    el.addEventListener("input", apply);
    el.addEventListener("change", apply);
  });
  apply();
}());
