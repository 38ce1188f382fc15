"""The leaderboard as one static HTML page (``leaderboard.html`` beside the markdown): per track a
sortable table (click a header), the paired comparison of each entry with the next, the track's
figures, a replay of chosen episodes (each track's winner on its first scenario, drawn on a canvas)
and the per-scenario table. No server and no network: the page's script and data are inline, the
figures are the PNGs of the same folder.

Opened as ``leaderboard.html#selftest`` the page checks itself once loaded (every column of every table
sorts both ways, every figure loaded, every replay drew frames) and writes the result as JSON into
``<pre id="selftest">``: what tests/test_html.py reads from a real headless browser."""

from __future__ import annotations

import dataclasses
import html
import json

import numpy as np

from bearing_env.registry import TRACKS, track_note

from .aggregate import ranked
from .evaluate import FAILED_RMS, SUCCESS_THRESHOLD
from .views import VERDICT_NOTE, VIEWS, statement, text

_STYLE = """
body{font:14px/1.45 system-ui,sans-serif;margin:0 auto;max-width:1300px;padding:0 16px;color:#222}
h1{font-size:24px}h2{margin-top:32px;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:8px 0;font-size:13px}th,td{border:1px solid #ddd;padding:3px 6px}
th{background:#f3f3f3;cursor:pointer;user-select:none;white-space:nowrap}th.asc:after{content:" ▲"}
th.desc:after{content:" ▼"}td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
td{vertical-align:top}td.budget{font-size:11px;min-width:24em}.scroll{overflow-x:auto}
tr.tied td.vs{color:#a60}.kind-rl td.entry{color:#c60}.kind-external td.entry{color:#080}
img{max-width:100%;border:1px solid #eee}nav a{margin-right:12px}
.replay{display:inline-block;margin:6px 12px 6px 0;vertical-align:top}.replay canvas{border:1px solid #ccc}
.small{color:#666;font-size:12px}.note{font-size:12px;color:#444}td.reverses{background:#fde2cf;font-weight:600}
"""

_SCRIPT = r"""
function cellValue(td){const v=td.getAttribute('data-value');return v===null?td.textContent.trim():parseFloat(v);}
function compare(x,y){return (typeof x==='number'&&typeof y==='number')?x-y:String(x).localeCompare(String(y));}
function sortTable(table,col,dir){
  const body=table.tBodies[0],rows=Array.from(body.rows);
  rows.sort((a,b)=>dir*compare(cellValue(a.cells[col]),cellValue(b.cells[col])));
  rows.forEach(r=>body.appendChild(r));
  Array.from(table.tHead.rows[0].cells).forEach((th,i)=>{th.classList.remove('asc','desc');
    if(i===col)th.classList.add(dir>0?'asc':'desc');});
}
document.querySelectorAll('table.sortable').forEach(t=>{
  Array.from(t.tHead.rows[0].cells).forEach((th,i)=>th.addEventListener('click',()=>{
    sortTable(t,i,th.classList.contains('asc')?-1:1);}));});
const replays=JSON.parse(document.getElementById('replay-data').textContent);
const drawn={};
function drawReplay(k,frame){
  const r=replays[k],c=document.getElementById('replay-'+k),g=c.getContext('2d');
  const [x0,x1,y0,y1]=r.box,s=Math.min(c.width/(x1-x0),c.height/(y1-y0));
  const X=x=>(x-x0)*s,Y=y=>c.height-(y-y0)*s;
  g.clearRect(0,0,c.width,c.height);
  const P=r.p[frame],T=r.target[frame];
  g.strokeStyle='#ccc';g.lineWidth=1;
  r.edges.forEach(([i,j])=>{g.beginPath();g.moveTo(X(P[i][0]),Y(P[i][1]));g.lineTo(X(P[j][0]),Y(P[j][1]));g.stroke();});
  for(let i=r.n_l;i<P.length;i++){g.strokeStyle='#888';g.beginPath();
    g.arc(X(T[i][0]),Y(T[i][1]),4,0,2*Math.PI);g.stroke();}
  P.forEach((q,i)=>{g.fillStyle=i<r.n_l?'#d62728':'#1f77b4';g.beginPath();g.arc(X(q[0]),Y(q[1]),4,0,2*Math.PI);g.fill();});
  document.getElementById('replay-t-'+k).textContent=
    't = '+r.t[frame].toFixed(2)+' s, worst error '+r.error[frame].toExponential(2)+' m';
  drawn[k]=(drawn[k]||0)+1;
}
replays.forEach((r,k)=>{
  const slider=document.getElementById('replay-slider-'+k),button=document.getElementById('replay-play-'+k);
  let timer=null;slider.max=r.t.length-1;
  slider.addEventListener('input',()=>drawReplay(k,+slider.value));
  button.addEventListener('click',()=>{if(timer){clearInterval(timer);timer=null;button.textContent='play';return;}
    button.textContent='pause';timer=setInterval(()=>{slider.value=(+slider.value+1)%r.t.length;
      drawReplay(k,+slider.value);},40);});
  drawReplay(k,0);
});
function selftest(){
  const out={tables:0,sorted:0,images:0,broken:[],replays:replays.length,replays_drawn:0};
  document.querySelectorAll('table.sortable').forEach(t=>{out.tables++;
    const rows=t.tBodies[0].rows.length;if(rows<2){out.sorted++;return;}
    const ordered=(col,dir)=>{sortTable(t,col,dir);
      const v=Array.from(t.tBodies[0].rows).map(r=>cellValue(r.cells[col]));
      return v.length===rows&&v.every((x,i)=>i===0||dir*compare(v[i-1],x)<=0);};
    const cols=t.tHead.rows[0].cells.length;let ok=true;
    for(let c=0;c<cols;c++)ok=ok&&ordered(c,1)&&ordered(c,-1);
    sortTable(t,0,1);if(ok)out.sorted++;});
  document.querySelectorAll('img').forEach(im=>{out.images++;if(!(im.complete&&im.naturalWidth>0))out.broken.push(im.getAttribute('src'));});
  replays.forEach((r,k)=>{drawReplay(k,r.t.length-1);if(drawn[k]>=2)out.replays_drawn++;});
  document.getElementById('selftest').textContent=JSON.stringify(out);
}
if(location.hash==='#selftest')window.addEventListener('load',selftest);
"""


def script_json(obj) -> str:
    """``obj`` as JSON safe inside a ``<script>`` element: every ``<``, ``>`` and ``&`` written as a \\u escape
    (JSON.parse reads them back), so no name can close the element (``</script>``) or open a comment
    (``<!--``) that stops the page's script."""
    return (
        json.dumps(obj, separators=(",", ":")).replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    )


def version_line(meta: dict) -> str:
    """Which episodes and which code made a page: the suite version, the code version, the libraries."""
    v = dict(meta.get("versions") or {})
    if not v:
        return ""
    libs = ", ".join(f"{k} {v[k]}" for k in ("numpy", "numba", "torch", "stable-baselines3") if k in v)
    return (
        f"Suite version {v.get('suite')} (the episodes), code {str(meta.get('code_version', ''))[:12]}, "
        f"bearing-formation {v.get('bearing-formation', '?')}; {libs}."
    )


def _e(x) -> str:
    return html.escape(str(x))


def _ci(v, fmt="{:.2f}") -> str:
    return f"{fmt.format(v[0])} [{fmt.format(v[1])}, {fmt.format(v[2])}]"


def _num(value: float, text: str) -> str:
    return f'<td class="num" data-value="{value if np.isfinite(value) else 1e300:.9g}">{_e(text)}</td>'


def _track_table(agg: dict, track: str, kinds: dict, conditions: dict) -> list[str]:
    pairs = {p["entry"]: p for p in agg.get("pairs", {}).get(track, [])}
    out = [
        '<div class="scroll"><table class="sortable"><thead><tr><th>rank</th><th>entry</th>'
        "<th>RMS error, geometric mean (m) [95 % CI]</th><th>vs next: RMS ratio [95 % CI]</th><th>P(better)</th>"
        "<th>score IQM [95 % CI]</th>"
        "<th>success [95 % CI]</th><th>failures</th><th>episodes × runs</th><th>budget</th></tr></thead><tbody>"
    ]
    for k, v in enumerate(ranked(agg, track), 1):
        p = pairs.get(v["entry"])
        geo = [10**x for x in v["objective_mean"]]
        cond = conditions.get(v["entry"], {})
        name = v["entry"] + ("" if v["complete"] else " (partial)")
        vs = (
            (
                _num(
                    p["ratio"][0],
                    f"×{p['ratio'][0]:.2f} [{p['ratio'][1]:.2f}, {p['ratio'][2]:.2f}]" + (" tied" if p["tied"] else ""),
                ).replace('class="num"', 'class="num vs"')
                + _num(p["p_better"], f"{p['p_better']:.2f}")
            )
            if p
            else '<td class="vs"></td><td></td>'
        )
        out.append(
            f'<tr class="kind-{_e(kinds.get(v["entry"], "analytic"))}{" tied" if p and p["tied"] else ""}">'
            f'{_num(k, str(k))}<td class="entry">{_e(name)}</td>{_num(geo[0], _ci(geo, "{:.3g}"))}{vs}'
            f"{_num(v['score_iqm'][0], _ci(v['score_iqm']))}{_num(v['success_rate'][0], _ci(v['success_rate']))}"
            f"{_num(v['failure_rate'], format(v['failure_rate'], '.0%'))}"
            f"{_num(v['episodes'], str(v['episodes']) + ' × ' + str(v['runs']))}"
            f'<td class="budget">{_e(cond.get("budget", ""))}</td></tr>'
        )
    return out + ["</tbody></table></div>"]


def _verdict_table(agg: dict, track: str) -> list[str]:
    """The track's verdict under every view (benchmark.views), reversing views marked."""
    lines = agg.get("verdicts", {}).get(track, [])
    if not lines:
        return []
    out = [
        f'<p class="note">{_e(VERDICT_NOTE.replace("**Bold**", "Shaded"))}</p>',
        '<div class="scroll"><table class="verdict"><thead><tr><th>comparison</th>'
        + "".join(f"<th>{_e(v.name)}</th>" for v in VIEWS)
        + "<th>verdict</th></tr></thead><tbody>",
    ]
    for line in lines:
        cells = "".join(
            f'<td class="{"reverses" if n in line["reversed_by"] else "agrees"}">{_e(text(n, v))}</td>'
            for n, v in line["views"].items()
        )
        out.append(
            f'<tr><td class="entry">{_e(line["comparison"] + ": " + line["entry"] + " vs " + line["against"])}'
            f"</td>{cells}<td>{_e(statement(line).partition(': ')[2])}</td></tr>"
        )
    return out + ["</tbody></table></div>"]


def _private_section(agg: dict, meta: dict) -> list[str]:
    """The private draw: every entry ranked on episodes from a secret seed, the submissions' gap."""
    info = meta.get("private_draw")
    if not info:
        return []
    out = [
        '<h2 id="private">Private draw</h2>',
        f"<p>Submitted entries ran, with every shipped entry for pairing, on {info['episodes']} episodes drawn from "
        f"a secret seed written here after the run: {info['seed']} (rerun with <code>--private-seed "
        f"{info['seed']}</code>). <em>gap</em>: private over public geometric-mean RMS error, 95 % CI; above 1, "
        "error the public episodes did not show. Left out (one fixed episode, the same on every draw): "
        f"{_e(', '.join(info['left_out_fixed']) or 'none')}.</p>",
    ]
    for t, v in agg.get("private_draw", {}).items():
        out += [
            f"<h3>{_e(t)}</h3>",
            '<div class="scroll"><table class="sortable"><thead><tr><th>rank</th>'
            "<th>entry</th><th>RMS error, geometric mean (m) [95 % CI]</th><th>gap: private / public [95 % CI]</th>"
            "</tr></thead><tbody>",
        ]
        for r in v["ranking"]:
            geo = [10**x for x in r["objective_mean"]]
            gap = _num(r["gap"][0], _ci(r["gap"])) if r["gap"] else "<td></td>"
            out.append(
                f'<tr class="{"submitted" if r["submitted"] else "shipped"}">{_num(r["rank"], str(r["rank"]))}'
                f'<td class="entry">{_e(r["entry"])}{" (submitted)" if r["submitted"] else ""}</td>'
                f"{_num(geo[0], _ci(geo, '{:.3g}'))}{gap}</tr>"
            )
        out.append("</tbody></table></div>")
    return out


def _scenario_table(agg: dict) -> list[str]:
    scen = list(dict.fromkeys(v["scenario"] for v in agg["per_scenario"].values()))
    head = "".join(f"<th>{_e(s)}</th>" for s in scen)
    out = [f'<div class="scroll"><table class="sortable"><thead><tr><th>entry</th>{head}</tr></thead><tbody>']
    for e in agg["entries"]:
        cells = []
        for s in scen:
            v = agg["per_scenario"].get((e, s))
            if v is None:
                cells.append('<td class="num" data-value="1e300">×</td>')
                continue
            x = v["rms_position_error_iqm"][0]
            cells.append(_num(x, f"{x:.2g}" + (f" ({v['failure_rate']:.0%} fail)" if v["failure_rate"] else "")))
        out.append(f'<tr><td class="entry">{_e(e)}</td>' + "".join(cells) + "</tr>")
    return out + ["</tbody></table></div>"]


def html_page(agg: dict, meta: dict, files: list[str], replays: list[dict]) -> str:
    """The page (a string): ``files`` are the figures in the same folder, ``replays`` from
    :func:`benchmark.evaluate.replay_record`."""
    kinds = {r["entry"]: r["kind"] for r in agg["episodes"]}
    tracks = [t for t in TRACKS if ranked(agg, t)]
    conditions = meta.get("conditions", {})
    body = [
        f"<h1>Leaderboard: suite <code>{_e(meta['suite'])}</code></h1>",
        f"<p>{meta['episodes']} episodes, wall time {meta['wall_time_s']:.0f} s. Command: "
        f"<code>{_e(meta['command'])}</code>. Ranked by the geometric mean of the worst follower's RMS position "
        f"error (a collision or divergence counts {FAILED_RMS:g} m); <em>vs next</em> is the paired ratio to the "
        "next entry on the same episodes with its 95 % CI (two-level stratified bootstrap) and the probability "
        "of doing better on an episode; <em>tied</em> where the CI includes 1. Success: final error below "
        f"{SUCCESS_THRESHOLD:g} m without failure. Click a column header to sort. The markdown version of this "
        'page is <a href="leaderboard.md">leaderboard.md</a>; every episode is in '
        '<a href="episodes.csv">episodes.csv</a>.</p>',
        f'<p class="small">{_e(version_line(meta))}</p>',
        "<nav>"
        + "".join(f'<a href="#track-{t}">{t}</a>' for t in tracks)
        + '<a href="#replays">replays</a><a href="#per-scenario">per scenario</a></nav>',
    ]
    if "leaderboard.png" in files:
        body.append('<p><img src="leaderboard.png" alt="every track: RMS error per entry"></p>')
    for t in tracks:
        body += [
            f'<h2 id="track-{t}">{t}</h2>',
            f"<p>{_e(track_note(t))}</p>",
            *_track_table(agg, t, kinds, conditions),
            *_verdict_table(agg, t),
        ]
        if f"curves_{t}.png" in files:
            body.append(f'<p><img src="curves_{t}.png" alt="{t}: error curves of the top entries"></p>')
    body += _private_section(agg, meta)
    body += [
        '<h2 id="replays">Replays</h2>',
        '<p class="small">Each track\'s first-ranked entry'
        + (f" and {_e(', '.join(meta['show']))} (<code>--show</code>)" if meta.get("show") else "")
        + " on the first episode of its first scenario: leaders "
        "red, followers blue, targets p*(t) as rings, graph edges grey (3-D formations drawn in x–y).</p>",
    ]
    for k, r in enumerate(replays):
        body.append(
            f'<div class="replay"><div><b>{_e(r["track"])}</b>: {_e(r["entry"])} on {_e(r["scenario"])} '
            f'(seed {r["seed"]}), {_e(r["outcome"])}</div><canvas id="replay-{k}" width="360" height="300">'
            f'</canvas><div><button id="replay-play-{k}">play</button> <input type="range" '
            f'id="replay-slider-{k}" min="0" value="0"> <span id="replay-t-{k}" class="small"></span>'
            "</div></div>"
        )
    body += [
        '<h2 id="per-scenario">Per scenario (RMS position error IQM, m; × = not applicable)</h2>',
        *_scenario_table(agg),
        '<pre id="selftest"></pre>',
    ]
    data = script_json(replays)
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>Leaderboard: {_e(meta['suite'])}</title><style>{_STYLE}</style></head><body>\n"
        + "\n".join(body)
        + f'\n<script type="application/json" id="replay-data">{data}</script>\n<script>{_SCRIPT}</script>'
        "\n</body></html>\n"
    )


def replay_jobs(agg: dict, jobs, show=()) -> list:
    """The episodes the page replays, as evaluate jobs (``Job.replay``, run by the executor like any job):
    each track's first-ranked entry, then each entry named in ``show``, on the first episode of the track's
    first scenario (for a distribution, its first formation)."""
    out = []
    for t in TRACKS:
        top = ranked(agg, t)
        if not top:
            continue
        first = next(j for j in jobs if not j.refined and j.track == t and j.entry.name == top[0]["entry"])
        for name in dict.fromkeys([top[0]["entry"], *show]):
            job = next(
                (
                    j
                    for j in jobs
                    if not j.refined
                    and j.track == t
                    and j.entry.name == name
                    and j.scenario.name == first.scenario.name
                ),
                None,
            )
            if job is not None:
                out.append(dataclasses.replace(job, seeds=first.seeds[:1], replay=True))
    return out


__all__ = ["html_page", "replay_jobs", "script_json"]
