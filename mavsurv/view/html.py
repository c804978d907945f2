"""A :class:`~mavsurv.view.scene.Scene` as one self-contained HTML page: inline SVG, CSS and script.

The page loads nothing from the network unless base-map tiles are asked for:
its Content-Security-Policy allows no source but the page itself (and the tile
server's origin, with ``tiles``).  Coordinates are projected with spherical Web
Mercator (EPSG:3857, the projection of XYZ tiles) at the zoom level that fits
the scene into about 1000 pixels, so tiles line up with the drawing.
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass
from urllib.parse import urlsplit

from mavsurv.view.scene import Scene, Shape

TILE_PX = 256
TARGET_PX = 1000.0
PAD_PX = 40.0
MAX_ZOOM = 22
EARTH_RADIUS_M = 6378137.0  # WGS-84 semi-major axis, the sphere of EPSG:3857
MAX_TILES = 400


def mercator_px(lat_deg: float, lon_deg: float, zoom: float) -> tuple[float, float]:
    """World pixel coordinates (x east, y south) of a point at ``zoom`` (256-pixel tiles).

    >>> mercator_px(0.0, 0.0, 0)
    (128.0, 128.0)
    """
    scale = TILE_PX * 2.0 ** zoom
    x = (lon_deg + 180.0) / 360.0 * scale
    s = math.sin(math.radians(lat_deg))
    y = (0.5 - math.log((1 + s) / (1 - s)) / (4 * math.pi)) * scale
    return x, y


@dataclass(frozen=True, slots=True)
class Projection:
    """Lat/lon -> page pixels: world pixels at ``zoom`` minus the page's top-left corner."""

    zoom: int
    x0: float
    y0: float
    width: float
    height: float
    lat_deg: float

    @classmethod
    def fit(cls, scene: Scene) -> Projection:
        """The largest whole zoom at which the scene fits :data:`TARGET_PX`, with padding."""
        south, west, north, east = scene.bounds()
        zoom = MAX_ZOOM
        while zoom > 0:
            xa, ya = mercator_px(north, west, zoom)
            xb, yb = mercator_px(south, east, zoom)
            if max(xb - xa, yb - ya) <= TARGET_PX:
                break
            zoom -= 1
        xa, ya = mercator_px(north, west, zoom)
        xb, yb = mercator_px(south, east, zoom)
        return cls(zoom=zoom, x0=xa - PAD_PX, y0=ya - PAD_PX, width=xb - xa + 2 * PAD_PX,
                   height=yb - ya + 2 * PAD_PX, lat_deg=(north + south) / 2)

    def __call__(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """Page pixels (x right, y down) of a point."""
        x, y = mercator_px(lat_deg, lon_deg, self.zoom)
        return x - self.x0, y - self.y0

    def px_per_m(self) -> float:
        """Pixels per metre on the ground at the scene's middle latitude."""
        return TILE_PX * 2.0 ** self.zoom / (2 * math.pi * EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg)))


def _marker_id(colour: str) -> str:
    return "arrow-" + colour[1:].lower()


def _attrs(shape: Shape, extra: dict[str, str]) -> str:
    a = {"data-kind": shape.kind, **extra, **shape.data}
    if shape.colour is not None:
        a["style"] = f"stroke:{shape.colour}" + (f";marker-end:url(#{_marker_id(shape.colour)})"
                                                  if shape.kind == "leg" else "")
    if shape.name is not None:
        a["data-name"] = shape.name
    if shape.info:
        a["data-info"] = json.dumps(shape.info, separators=(",", ":"))
    return " ".join(f'{k}="{html.escape(v, quote=True)}"' for k, v in a.items())


def _pts(proj: Projection, shape: Shape) -> str:
    return " ".join(f"{x:.1f},{y:.1f}" for x, y in (proj(a, b) for a, b in shape.points))


def svg_element(proj: Projection, shape: Shape, order: int) -> str:
    """One shape as an SVG element carrying the test contract's ``data-*`` attributes."""
    extra = {"class": shape.kind}
    if shape.geometry == "polygon":
        return f"<polygon {_attrs(shape, extra)} points=\"{_pts(proj, shape)}\"><title>" \
               f"{html.escape(shape.name or shape.kind)}</title></polygon>"
    if shape.geometry == "polyline":
        return f"<polyline {_attrs(shape, extra)} points=\"{_pts(proj, shape)}\"/>"
    x, y = proj(*shape.points[0])
    if shape.geometry == "circle":
        r = shape.radius_m * proj.px_per_m()
        return f'<circle {_attrs(shape, extra)} cx="{x:.1f}" cy="{y:.1f}" r="{r:.1f}"/>'
    label = html.escape(shape.name or "")
    if shape.kind == "item":
        seq = shape.info.get("seq", str(order))
        return (f'<g {_attrs(shape, extra)} tabindex="0"><circle cx="{x:.1f}" cy="{y:.1f}" r="5"/>'
                f'<text x="{x + 7:.1f}" y="{y - 7:.1f}">{html.escape(seq)}</text></g>')
    return (f'<g {_attrs(shape, extra)} tabindex="0"><circle cx="{x:.1f}" cy="{y:.1f}" r="9"/>'
            f'<text x="{x + 12:.1f}" y="{y + 4:.1f}">{label}</text></g>')


def tile_images(proj: Projection, template: str) -> list[str]:
    """``<image>`` elements of the XYZ tiles under the drawing (``{z}``, ``{x}``, ``{y}`` in ``template``)."""
    n = 2 ** proj.zoom
    tx0, ty0 = int(proj.x0 // TILE_PX), int(proj.y0 // TILE_PX)
    tx1, ty1 = int((proj.x0 + proj.width) // TILE_PX), int((proj.y0 + proj.height) // TILE_PX)
    out = []
    for ty in range(max(ty0, 0), min(ty1, n - 1) + 1):
        for tx in range(tx0, tx1 + 1):
            url = template.replace("{z}", str(proj.zoom)).replace("{x}", str(tx % n)).replace("{y}", str(ty))
            out.append(f'<image data-kind="tile" href="{html.escape(url, quote=True)}" '
                       f'x="{tx * TILE_PX - proj.x0:.1f}" y="{ty * TILE_PX - proj.y0:.1f}" '
                       f'width="{TILE_PX}" height="{TILE_PX}"/>')
    return out[:MAX_TILES]


def tile_origin(template: str) -> str:
    """The scheme and host of a tile template, for the page's Content-Security-Policy.

    Raises:
        ValueError: not an http(s) URL with ``{z}``, ``{x}`` and ``{y}``.
    """
    parts = urlsplit(template)
    if parts.scheme not in ("http", "https") or not parts.netloc:
        raise ValueError(f"{template!r} is not an http(s) URL")
    missing = [k for k in ("{z}", "{x}", "{y}") if k not in template]
    if missing:
        raise ValueError(f"{template!r} lacks {', '.join(missing)}")
    return f"{parts.scheme}://{parts.netloc}"


_STYLE = """
body{margin:0;font:14px system-ui,sans-serif;background:#f4f1ea;color:#222;display:flex}
#map{flex:1;min-width:0} svg{display:block;width:100%;height:auto;background:#e8efe4}
.area{fill:none;stroke:#2b5d34;stroke-width:2}.grid{stroke:#9ab39d;stroke-width:.5}
.no-fly{fill:#d33;fill-opacity:.45;stroke:#a00}.fence{fill:none;stroke:#c60;stroke-width:2;stroke-dasharray:6 4}
.leg{stroke:#1565c0;stroke-width:2.5;fill:none;marker-end:url(#arrow)}
.item circle{fill:#fff;stroke:#1565c0;stroke-width:2}.item text{font-size:10px;fill:#0d3c78}
.target circle{fill:#ffca28;stroke:#6d4c00;stroke-width:2}.target text{font-weight:600}
.leg,.grid,.area{pointer-events:none}
.item,.target{cursor:pointer}li.item:hover{background:#e3f2fd}.sel circle{stroke:#e91e63;stroke-width:3}
aside{width:300px;padding:12px;border-left:1px solid #ccc;background:#fff;overflow:auto;max-height:100vh}
#tip{position:fixed;pointer-events:none;background:#222;color:#fff;padding:4px 8px;border-radius:4px;display:none}
table{border-collapse:collapse}td{padding:1px 6px;border-bottom:1px solid #eee}
.base circle{fill:#222;stroke:#fff;stroke-width:2}.base text{font-weight:600}
#schedule td{font-size:11px}#schedule .swatch{display:inline-block;width:12px;height:12px}
"""

_SCRIPT = """
(function(){
const tip=document.getElementById('tip'),panel=document.getElementById('fields');
function rows(info){
  return Object.entries(info).map(([k,v])=>'<tr><td>'+esc(k)+'</td><td>'+esc(v)+'</td></tr>').join('');}
function esc(s){return String(s).replace(/[&<>"]/g,c=>({'&':'&amp;','<':'&lt;','>':'&gt;','"':'&quot;'}[c]));}
document.querySelectorAll('[data-kind="target"]').forEach(el=>{
  const info=JSON.parse(el.dataset.info||'{}');
  el.addEventListener('mouseenter',()=>{tip.style.display='block';
    const lag=info['planned time lag']||'not planned';
    tip.textContent=el.dataset.name+' (weight '+info.weight+'): planned time lag '+lag;});
  el.addEventListener('mousemove',e=>{tip.style.left=(e.clientX+14)+'px';tip.style.top=(e.clientY+14)+'px';});
  el.addEventListener('mouseleave',()=>{tip.style.display='none';});
});
document.querySelectorAll('[data-kind="item"]').forEach(el=>{
  el.addEventListener('click',()=>{
    document.querySelectorAll('.sel').forEach(s=>s.classList.remove('sel'));el.classList.add('sel');
    panel.innerHTML='<h3>'+esc(el.dataset.name)+'</h3><table>'+rows(JSON.parse(el.dataset.info||'{}'))+'</table>';});
});
})();
"""

_ORDER = ("area", "grid", "fence", "no-fly", "leg", "item", "base", "target")


@dataclass(frozen=True, slots=True)
class LiveParts:
    """What the live page (:mod:`mavsurv.view.live_page`) adds: SVG layers, side panel, script."""

    svg: str
    aside: str
    script: str
    style: str


def _schedule_table(scene: Scene) -> str:
    """A fleet's schedule: one ``data-kind="sortie"`` row per sortie, its slot's colour as a swatch."""
    if not scene.schedule:
        return ""
    cols = [k for k in scene.schedule[0] if k != "colour"]
    head = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
    rows = []
    for r in scene.schedule:
        colour = r.get("colour", "")
        swatch = f'<span class="swatch" style="background:{html.escape(colour)}"></span> ' if colour else ""
        cells = "".join(f"<td>{swatch if c == 'slot' else ''}{html.escape(r.get(c, ''))}</td>" for c in cols)
        attrs = " ".join(f'data-{k}="{html.escape(r.get(k, ""), quote=True)}"' for k in ("sysid", "slot", "role"))
        rows.append(f'<tr data-kind="sortie" {attrs}>{cells}</tr>')
    return f'<h3>Schedule</h3><table id="schedule"><tr>{head}</tr>{"".join(rows)}</table>'


#: An empty scene's projection: zoom 18 (about 0.6 m a pixel at 45°), placed by the page's script.
_AUTO = Projection(zoom=18, x0=0.0, y0=0.0, width=1000.0, height=800.0, lat_deg=0.0)


def render_html(scene: Scene, tiles: str | None = None, live: LiveParts | None = None) -> str:
    """The page.  ``tiles``: an XYZ URL template (``https://host/{z}/{x}/{y}.png``) drawn underneath.

    ``live``: the live page's parts; an empty scene is then placed around the first vehicle heard.

    Raises:
        ValueError: ``tiles`` is not a usable template, or the scene is empty without ``live``.
    """
    if not scene.shapes and live is None:
        raise ValueError("an empty scene has nothing to draw")
    proj = Projection.fit(scene) if scene.shapes else _AUTO
    img_src = "data:"
    under: list[str] = []
    if tiles is not None:
        img_src += " " + tile_origin(tiles)
        under = tile_images(proj, tiles)
    body = []
    for kind in _ORDER:
        body.append(f'<g data-layer="{kind}">')
        shapes = scene.of_kind(kind)
        body += [svg_element(proj, s, i) for i, s in enumerate(shapes) if s.geometry != "listed"]
        body.append("</g>")
    counts = {k: len(scene.of_kind(k)) for k in _ORDER}
    csp = f"default-src 'none'; style-src 'unsafe-inline'; script-src 'unsafe-inline'; img-src {img_src}"
    if live is not None:
        csp += "; connect-src 'self'"
    auto = ' data-auto="1"' if not scene.shapes else ""
    listed = "".join(f'<li {_attrs(s, {"class": "item"})} tabindex="0">'
                     f'{html.escape(s.name or "")}</li>' for s in scene.shapes if s.geometry == "listed")
    legend = "".join(f"<tr><td>{k}</td><td>{v}</td></tr>" for k, v in counts.items() if v and k != "grid")
    colours = sorted({s.colour for s in scene.shapes if s.colour is not None})
    markers = "".join(f'<marker id="{_marker_id(c)}" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="5" '
                      f'markerHeight="5" orient="auto"><path d="M0,0L10,5L0,10z" fill="{c}"/></marker>'
                      for c in colours)
    schedule = _schedule_table(scene)
    title = html.escape(scene.title)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="{csp}">
<meta name="viewport" content="width=device-width,initial-scale=1">
<title>mavsurv: {title}</title><link rel="icon" href="data:,">
<style>{_STYLE}{live.style if live else ""}</style></head>
<body><div id="map"><svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {proj.width:.0f} {proj.height:.0f}"
 data-zoom="{proj.zoom}" data-x0="{proj.x0:.3f}" data-y0="{proj.y0:.3f}"{auto}>
<defs><marker id="arrow" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="5" markerHeight="5" orient="auto">
<path d="M0,0L10,5L0,10z" fill="#1565c0"/></marker>{markers}</defs>
<g data-layer="tiles">{"".join(under)}</g>
{chr(10).join(body)}
{live.svg if live else ""}
</svg></div>
<aside><h2>{title}</h2>{live.aside if live else ""}<table>{legend}</table>{schedule}<p>Hover a target for its
planned time lag; click a mission item for its fields.</p><div id="fields"></div>
<h3>Items without a position</h3><ol id="listed">{listed}</ol></aside><div id="tip"></div>
<script>{_SCRIPT}</script>{f"<script>{live.script}</script>" if live else ""}</body></html>
"""
