#include "eval/report_html.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <tuple>

#include "core/artifacts.h"
#include "core/classes.h"
#include "eval/summary.h"
#include "eval/table_model.h"

namespace wmfc {
namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

namespace {

// Six significant digits: enough for a figure, a third of the bytes of a round-trip double.
// NaN and ±inf become null in the page's JSON (the script reads null η as "never fires").
json figure(double v) {
  if (!std::isfinite(v)) return nullptr;
  return std::stod(fmt::format("{:.6g}", v));
}

// The verdict's Markdown paragraphs as HTML (**bold** only; the rest is plain text).
std::string verdict_html(const std::string& markdown) {
  std::string body = markdown;
  const std::string heading = "## Verdict\n\n";
  if (body.rfind(heading, 0) == 0) body = body.substr(heading.size());
  std::string out;
  std::size_t start = 0;
  while (start < body.size()) {
    std::size_t end = body.find("\n\n", start);
    if (end == std::string::npos) end = body.size();
    std::string paragraph = html_escape(body.substr(start, end - start));
    for (bool open = true;; open = !open) {
      const std::size_t at = paragraph.find("**");
      if (at == std::string::npos) break;
      paragraph.replace(at, 2, open ? "<strong>" : "</strong>");
    }
    if (!paragraph.empty()) out += "<p>" + paragraph + "</p>\n";
    start = end + 2;
  }
  return out;
}

// What the script draws: the videos, every per_video.csv row's decision and bands, and the
// per-pair score traces by metric, video and model.
json page_data(const EvalReport& report, const std::vector<PerVideoRow>& rows,
               const std::vector<FrameScoreRow>& frames) {
  json data;
  std::string title;
  for (VideoClass c : kVideoClasses) {
    title += (title.empty() ? "" : ", ") + std::to_string(report.videos.at(c)) + " " +
             (c == VideoClass::kOod ? "OOD" : to_string(c));
  }
  data["title"] = title + " test videos";
  data["readout"] = to_string(report.readout);
  data["two_sided"] = report.test == ScoreTest::kTwoSided;
  data["metrics"] = report.metrics;
  data["quantiles"] = report.quantiles;
  data["metric"] = verdict_of(report).best.metric;
  data["quantile"] = report.detection.quantile;
  json model_classes = json::array();
  for (VideoClass c : kModelClasses)
    model_classes.push_back(to_string(c));
  data["models"] = model_classes;

  json videos = json::array();
  std::set<std::string> seen;
  json decisions = json::array();
  for (const PerVideoRow& r : rows) {
    if (seen.insert(r.id).second) {
      videos.push_back({{"id", r.id},
                        {"class", to_string(r.video_class)},
                        {"scenario", r.scenario},
                        {"onset_s", figure(r.onset_s)},
                        {"pairs", r.pairs}});
    }
    json eta, eta_low, score, fired;
    for (const auto& [c, cr] : r.classes) {
      eta[to_string(c)] = figure(cr.eta);
      eta_low[to_string(c)] = figure(cr.eta_low);
      score[to_string(c)] = figure(cr.score);
      fired[to_string(c)] = figure(cr.fired_s);
    }
    decisions.push_back({{"id", r.id},
                         {"metric", r.metric},
                         {"quantile", r.quantile},
                         {"k_hat_s", figure(r.k_hat_s)},
                         {"decision", to_string(r.decision(report.readout))},
                         {"undecided", r.undecided},
                         {"eta", eta},
                         {"eta_low", eta_low},
                         {"score", score},
                         {"fired_s", fired}});
  }
  data["videos"] = videos;
  data["rows"] = decisions;

  // (metric, id, model) → pairs in order.
  std::map<std::tuple<std::string, std::string, VideoClass>, std::vector<const FrameScoreRow*>>
      series;
  for (const FrameScoreRow& f : frames)
    series[{f.metric, f.id, f.model}].push_back(&f);
  json traces = json::object();
  for (auto& [key, points] : series) {
    const auto& [metric, id, model] = key;
    std::sort(points.begin(), points.end(),
              [](const FrameScoreRow* a, const FrameScoreRow* b) { return a->pair < b->pair; });
    json& trace = traces[metric][id];
    json t = json::array(), s = json::array();
    for (const FrameScoreRow* p : points) {
      t.push_back(figure(p->seconds));
      s.push_back(figure(p->score));
    }
    if (!trace.contains("t")) trace["t"] = t;
    trace[to_string(model)] = s;
  }
  data["traces"] = traces;
  return data;
}

constexpr const char* kStyle = R"css(
body { font: 14px/1.4 system-ui, sans-serif; margin: 1.5em auto; max-width: 1200px; color: #222; padding: 0 1em; }
h1 { font-size: 1.5em; } h2 { border-bottom: 1px solid #ccc; margin-top: 2em; } h3 { font-size: 1.05em; }
table { border-collapse: collapse; margin: 0.5em 0 1em; }
th, td { border: 1px solid #ddd; padding: 3px 7px; text-align: right; vertical-align: middle; }
th:first-child, td:first-child { text-align: left; }
thead th { background: #f3f3f3; }
td.best { background: #e8f4e8; }
p.note { color: #555; margin: 0.2em 0; font-size: 0.92em; }
#verdict { background: #f6f8fb; border-left: 4px solid #1f77b4; padding: 0.3em 1em; }
.controls label { margin-right: 1.2em; }
.controls select { margin-left: 0.3em; }
#distributions { display: flex; flex-wrap: wrap; gap: 1.5em; }
#videos th { cursor: pointer; user-select: none; }
#videos th[data-sort]::after { content: " \2195"; color: #aaa; }
#videos tr.mistake td { background: #fde8e8; }
#videos tr.mistake td.outcome { color: #b00; font-weight: bold; }
#videos td.id, #videos td.class, #videos td.scenario, #videos td.decision { text-align: left; }
.legend span { margin-right: 1em; }
.swatch { display: inline-block; width: 0.9em; height: 0.9em; vertical-align: -0.1em; margin-right: 0.3em; }
)css";

constexpr const char* kScript = R"js(
(function () {
  'use strict';
  var errors = 0;
  window.addEventListener('error', function (e) {
    errors += 1;
    document.body.setAttribute('data-errors', String(errors));
    document.body.setAttribute('data-error-message', String(e.message) + ' at line ' + e.lineno);
  });
  var data = JSON.parse(document.getElementById('wmfc-data').textContent);
  var SVG = 'http://www.w3.org/2000/svg';
  var colours = { success: '#1f77b4', failure: '#ff7f0e', ood: '#8c3fbf' };
  var state = { metric: data.metric, quantile: data.quantile, cls: '', scenario: '', outcome: '',
                sort: 'outcome', dir: -1 };

  function readHash() {
    location.hash.replace(/^#/, '').split('&').forEach(function (part) {
      var kv = part.split('=');
      if (!kv[0]) return;
      var v = decodeURIComponent(kv[1] || '');
      if (kv[0] === 'metric' && data.metrics.indexOf(v) >= 0) state.metric = v;
      if (kv[0] === 'quantile' && data.quantiles.indexOf(Number(v)) >= 0) state.quantile = Number(v);
      if (kv[0] === 'class') state.cls = v;
      if (kv[0] === 'scenario') state.scenario = v;
      if (kv[0] === 'outcome') state.outcome = v;
    });
  }
  function writeHash() {
    var parts = ['metric=' + encodeURIComponent(state.metric), 'quantile=' + state.quantile];
    if (state.cls) parts.push('class=' + encodeURIComponent(state.cls));
    if (state.scenario) parts.push('scenario=' + encodeURIComponent(state.scenario));
    if (state.outcome) parts.push('outcome=' + state.outcome);
    try { history.replaceState(null, '', '#' + parts.join('&')); } catch (e) { /* file: URLs */ }
  }
  function el(name, attrs, text) {
    var e = document.createElement(name);
    Object.keys(attrs || {}).forEach(function (k) { e.setAttribute(k, attrs[k]); });
    if (text !== undefined) e.textContent = text;
    return e;
  }
  function svg(name, attrs, text) {
    var e = document.createElementNS(SVG, name);
    Object.keys(attrs || {}).forEach(function (k) { e.setAttribute(k, attrs[k]); });
    if (text !== undefined) e.textContent = text;
    return e;
  }
  function num(x, digits) {
    return x === null || x === undefined || !isFinite(x) ? '\u2013' : Number(x).toFixed(digits);
  }
  function etaText(x) { return x === null ? '\u221e' : Number(x).toPrecision(4); }
  var videos = {};
  data.videos.forEach(function (v) { videos[v.id] = v; });
  function currentRows() {
    return data.rows.filter(function (r) {
      return r.metric === state.metric && Math.abs(r.quantile - state.quantile) < 1e-12;
    });
  }
  function outcomeOf(r) { return r.decision === videos[r.id].class ? 'correct' : 'mistake'; }

  function select(id, label, options, value, onchange) {
    var l = el('label', {}, label);
    var s = el('select', { id: id });
    options.forEach(function (o) {
      var opt = el('option', { value: String(o[0]) }, o[1]);
      if (String(o[0]) === String(value)) opt.setAttribute('selected', '');
      s.appendChild(opt);
    });
    s.addEventListener('change', function () { onchange(s.value); render(); });
    l.appendChild(s);
    return l;
  }

  function controls() {
    var box = document.getElementById('controls');
    box.textContent = '';
    box.appendChild(select('metric', 'metric', data.metrics.map(function (m) { return [m, m]; }),
                           state.metric, function (v) { state.metric = v; }));
    box.appendChild(select('quantile', 'q', data.quantiles.map(function (q) { return [q, q.toFixed(2)]; }),
                           state.quantile, function (v) { state.quantile = Number(v); }));
    var scenarios = {};
    data.videos.forEach(function (v) { scenarios[v.scenario] = true; });
    box.appendChild(select('filter-class', 'class',
                           [['', 'all']].concat(['success', 'failure', 'ood'].map(function (c) { return [c, c]; })),
                           state.cls, function (v) { state.cls = v; }));
    box.appendChild(select('filter-scenario', 'scenario',
                           [['', 'all']].concat(Object.keys(scenarios).sort().map(function (s) { return [s, s || '(none)']; })),
                           state.scenario, function (v) { state.scenario = v; }));
    box.appendChild(select('filter-outcome', 'outcome', [['', 'all'], ['mistake', 'mistakes'], ['correct', 'correct']],
                           state.outcome, function (v) { state.outcome = v; }));
  }

  // Per model: a histogram of the test videos' trajectory scores by true class, and its η.
  function distributions(rows) {
    var box = document.getElementById('distributions');
    box.textContent = '';
    data.models.forEach(function (m) {
      var scores = rows.map(function (r) { return r.score[m]; }).filter(function (x) { return x !== null; });
      var eta = rows.length ? rows[0].eta[m] : null;
      var lo = Math.min.apply(null, scores.concat(eta === null ? [] : [eta]));
      var hi = Math.max.apply(null, scores.concat(eta === null ? [] : [eta]));
      if (!(hi > lo)) { hi = lo + 1; }
      var bins = 20, w = 380, h = 190, left = 36, bottom = 30, top = 22;
      var counts = [];
      for (var b = 0; b < bins; b += 1) counts.push({ success: 0, failure: 0, ood: 0 });
      rows.forEach(function (r) {
        var s = r.score[m];
        if (s === null) return;
        var b = Math.min(bins - 1, Math.floor((s - lo) / (hi - lo) * bins));
        counts[b][videos[r.id].class] += 1;
      });
      var most = 1;
      counts.forEach(function (c) { most = Math.max(most, c.success + c.failure + c.ood); });
      var g = svg('svg', { width: w, height: h, class: 'distribution', 'data-model': m });
      g.appendChild(svg('text', { x: left, y: 14, 'font-size': 12 }, m + ' model: trajectory ' + state.metric));
      var bw = (w - left - 8) / bins;
      counts.forEach(function (c, b) {
        var y = h - bottom;
        ['success', 'failure', 'ood'].forEach(function (k) {
          var bh = c[k] / most * (h - bottom - top);
          if (bh <= 0) return;
          y -= bh;
          var rect = svg('rect', { x: left + b * bw, y: y, width: bw - 1, height: bh, fill: colours[k] });
          rect.appendChild(svg('title', {}, c[k] + ' ' + k));
          g.appendChild(rect);
        });
      });
      g.appendChild(svg('line', { x1: left, x2: w - 8, y1: h - bottom, y2: h - bottom, stroke: '#444' }));
      g.appendChild(svg('text', { x: left, y: h - bottom + 14, 'font-size': 10 }, lo.toPrecision(4)));
      g.appendChild(svg('text', { x: w - 8, y: h - bottom + 14, 'font-size': 10, 'text-anchor': 'end' }, hi.toPrecision(4)));
      g.appendChild(svg('text', { x: 4, y: top + 8, 'font-size': 10 }, String(most)));
      if (eta !== null) {
        var x = left + (eta - lo) / (hi - lo) * (w - left - 8);
        g.appendChild(svg('line', { x1: x, x2: x, y1: top, y2: h - bottom, stroke: '#c00', 'stroke-dasharray': '4 3', class: 'threshold' }));
        g.appendChild(svg('text', { x: x + 3, y: top + 10, 'font-size': 11, fill: '#c00' }, '\u03b7 = ' + etaText(eta)));
      }
      g.appendChild(svg('text', { x: left, y: h - 4, 'font-size': 10, fill: '#555' },
                        'test videos by true class; \u03b7 at q = ' + state.quantile.toFixed(2)));
      box.appendChild(g);
    });
  }

  // One video's score under each model against its band, the onset (grey) and k̂ (black).
  function traceSvg(r) {
    var tr = (data.traces[state.metric] || {})[r.id];
    if (!tr) return el('span', {}, 'no per-pair scores');
    var w = 330, ph = 52, gap = 6, left = 4, right = 4;
    var h = data.models.length * (ph + gap);
    var t = tr.t, tmax = t.length ? t[t.length - 1] : 1;
    var onset = videos[r.id].onset_s;
    tmax = Math.max(tmax, onset === null ? 0 : onset, r.k_hat_s === null ? 0 : r.k_hat_s) || 1;
    var g = svg('svg', { width: w, height: h, class: 'trace', 'data-id': r.id });
    function xOf(s) { return left + s / tmax * (w - left - right); }
    data.models.forEach(function (m, i) {
      var ys = tr[m] || [];
      var eta = r.eta[m];
      var vals = ys.filter(function (y) { return y !== null; });
      var lo = Math.min.apply(null, vals.concat(eta === null ? [] : [eta]));
      var hi = Math.max.apply(null, vals.concat(eta === null ? [] : [eta]));
      if (!(hi > lo)) { hi = lo + 1; }
      var y0 = i * (ph + gap);
      function yOf(v) { return y0 + ph - (v - lo) / (hi - lo) * (ph - 4) - 2; }
      g.appendChild(svg('rect', { x: left, y: y0, width: w - left - right, height: ph, fill: '#fafafa', stroke: '#ddd' }));
      var pts = [];
      ys.forEach(function (y, k) { if (y !== null) pts.push(xOf(t[k]).toFixed(1) + ',' + yOf(y).toFixed(1)); });
      var line = svg('polyline', { points: pts.join(' '), fill: 'none', stroke: colours[m], 'stroke-width': 1.5, class: 'score' });
      line.appendChild(svg('title', {}, m + ' model score'));
      g.appendChild(line);
      if (eta !== null) {
        g.appendChild(svg('line', { x1: left, x2: w - right, y1: yOf(eta), y2: yOf(eta), stroke: colours[m], 'stroke-dasharray': '5 3', class: 'band' }));
      }
      g.appendChild(svg('text', { x: left + 3, y: y0 + 11, 'font-size': 10, fill: colours[m] },
                        m + ' \u03b7 = ' + etaText(eta)));
      var fired = r.fired_s[m];
      if (fired !== null) {
        g.appendChild(svg('circle', { cx: xOf(fired), cy: y0 + ph / 2, r: 3, fill: colours[m], class: 'fired' }));
      }
    });
    if (onset !== null) {
      g.appendChild(svg('line', { x1: xOf(onset), x2: xOf(onset), y1: 0, y2: h, stroke: '#888', 'stroke-dasharray': '2 2', class: 'onset-line' }));
    }
    if (r.k_hat_s !== null) {
      g.appendChild(svg('line', { x1: xOf(r.k_hat_s), x2: xOf(r.k_hat_s), y1: 0, y2: h, stroke: '#000', class: 'detection' }));
    }
    return g;
  }

  var columns = [
    ['id', 'video', function (r) { return r.id; }],
    ['class', 'class', function (r) { return videos[r.id].class; }],
    ['scenario', 'scenario', function (r) { return videos[r.id].scenario; }],
    ['decision', 'decision', function (r) { return r.decision + (r.undecided ? ' (0,0)' : ''); }],
    ['outcome', 'outcome', outcomeOf],
    ['onset', 'onset (s)', function (r) { return videos[r.id].onset_s; }],
    ['k_hat', 'k\u0302 (s)', function (r) { return r.k_hat_s; }],
    ['delay', 'k\u0302 \u2212 onset (s)', function (r) {
      var o = videos[r.id].onset_s;
      return r.k_hat_s === null || o === null ? null : r.k_hat_s - o;
    }]
  ];

  function videoTable(rows) {
    var box = document.getElementById('videos');
    box.textContent = '';
    var col = columns.filter(function (c) { return c[0] === state.sort; })[0] || columns[4];
    rows = rows.slice().sort(function (a, b) {
      var x = col[2](a), y = col[2](b);
      if (x === y) return a.id < b.id ? -1 : a.id > b.id ? 1 : 0;
      if (x === null) return 1;
      if (y === null) return -1;
      return (x < y ? -1 : 1) * state.dir;
    });
    var table = el('table', { id: 'video-table' });
    var head = el('tr');
    columns.forEach(function (c) {
      var th = el('th', { 'data-sort': c[0] }, c[1]);
      th.addEventListener('click', function () {
        state.dir = state.sort === c[0] ? -state.dir : 1;
        state.sort = c[0];
        render();
      });
      head.appendChild(th);
    });
    head.appendChild(el('th', {}, 'scores against both bands'));
    var thead = el('thead');
    thead.appendChild(head);
    table.appendChild(thead);
    var body = el('tbody');
    var shown = 0, mistakes = 0;
    rows.forEach(function (r) {
      var v = videos[r.id], outcome = outcomeOf(r);
      var tr = el('tr', { 'data-id': r.id, 'data-class': v.class, 'data-scenario': v.scenario,
                          'data-outcome': outcome, 'class': outcome });
      var visible = (!state.cls || state.cls === v.class) && (!state.scenario || state.scenario === v.scenario) &&
                    (!state.outcome || state.outcome === outcome);
      if (!visible) tr.hidden = true;
      else { shown += 1; if (outcome === 'mistake') mistakes += 1; }
      columns.forEach(function (c) {
        var x = c[2](r);
        tr.appendChild(el('td', { 'class': c[0] }, typeof x === 'number' || x === null ? num(x, 2) : x));
      });
      var cell = el('td', { 'class': 'traces' });
      if (visible) cell.appendChild(traceSvg(r));
      tr.appendChild(cell);
      body.appendChild(tr);
    });
    table.appendChild(body);
    var summary = el('p', { id: 'video-summary' });
    summary.appendChild(el('strong', { id: 'mistake-count' }, String(mistakes)));
    summary.appendChild(document.createTextNode(' mistakes among the ' + shown + ' videos shown (' +
        state.metric + ', q = ' + state.quantile.toFixed(2) + ', class read ' +
        (data.readout === 'at_detection' ? 'at the detection time' : 'at the end') + ')'));
    box.appendChild(summary);
    box.appendChild(table);
  }

  function render() {
    writeHash();
    var rows = currentRows();
    distributions(rows);
    videoTable(rows);
  }

  readHash();
  document.getElementById('title').textContent = 'wmfc evaluation: ' + data.title;
  var legend = document.getElementById('legend');
  ['success', 'failure', 'ood'].forEach(function (c) {
    var s = el('span');
    s.appendChild(el('span', { 'class': 'swatch', style: 'background:' + colours[c] }));
    s.appendChild(document.createTextNode(c));
    legend.appendChild(s);
  });
  controls();
  render();
  document.body.setAttribute('data-status', 'rendered');
})();
)js";

}  // namespace

std::string report_html(const EvalReport& report, const std::vector<PerVideoRow>& rows,
                        const std::vector<FrameScoreRow>& frames, const fs::path& folder) {
  std::string data = page_data(report, rows, frames)
                         .dump(-1, ' ', false, json::error_handler_t::replace);
  // "</script>" inside the JSON would end its element.
  for (std::size_t at = data.find("</"); at != std::string::npos; at = data.find("</", at + 3))
    data.replace(at, 2, "<\\/");
  return std::string("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n") +
         "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
         "<title>wmfc evaluation</title>\n<style>" + kStyle + "</style>\n</head>\n<body>\n" +
         "<h1 id=\"title\">wmfc evaluation</h1>\n<section id=\"verdict\">\n" +
         verdict_html(verdict_markdown(report, folder)) + "</section>\n" +
         "<h2>Tables</h2>\n" + report_tables_html(report) +
         "<h2>Choose</h2>\n<div class=\"controls\" id=\"controls\"></div>\n"
         "<p class=\"legend\" id=\"legend\"></p>\n"
         "<h2>Score distributions and thresholds</h2>\n<div id=\"distributions\"></div>\n"
         "<h2>Test videos</h2>\n<p class=\"note\">Each video's score under each model (solid) "
         "against that model's threshold \u03b7 (dashed), the onset k_human (grey, dotted), the "
         "detection time k\u0302 (black) and each detector's first firing (dot). Click a column "
         "to sort; mistakes are red and listed first.</p>\n<div id=\"videos\"></div>\n"
         "<script type=\"application/json\" id=\"wmfc-data\">" + data + "</script>\n" +
         "<script>" + kScript + "</script>\n</body>\n</html>\n";
}

fs::path write_report_html(const EvalReport& report, const std::vector<PerVideoRow>& rows,
                           const std::vector<FrameScoreRow>& frames, const fs::path& folder) {
  const fs::path file = folder / "report.html";
  atomic_write_text(file, report_html(report, rows, frames, folder));
  return file;
}

}  // namespace wmfc
