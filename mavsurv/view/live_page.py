"""The live page's own parts: vehicle layer, lag bars, vehicle table, control buttons, and its script.

The script opens a WebSocket to ``/ws`` on the page's own origin (with the page's
``token`` query, when there is one), redraws each snapshot the server pushes, and
reconnects a second after the socket closes.  It keeps the last 200 frame times
(ms spent drawing one snapshot) in ``window.mavsurvFrameMs`` for the tests.
"""

from __future__ import annotations

from mavsurv.view.html import LiveParts

CONTROL_ACTIONS = ("pause", "resume", "rtl", "goto-item")

_STYLE = """
.vehicle circle{fill:#7b1fa2;stroke:#fff;stroke-width:2}.vehicle line{stroke:#7b1fa2;stroke-width:3}
.vehicle text{font-weight:700;fill:#4a148c}.vehicle.lost circle{fill:#9e9e9e}.vehicle.lost text{fill:#d32f2f}
.trail{fill:none;stroke:#ab47bc;stroke-width:1.5;stroke-opacity:.7;pointer-events:none}
.lag{margin:3px 0;font-size:12px}.lag .bar{height:8px;background:#ddd;border-radius:4px;overflow:hidden}
.lag .fill{height:100%;background:#43a047}.lag.amber .fill{background:#ffb300}.lag.red .fill{background:#e53935}
.lag.unplanned .fill{background:#90a4ae}#conn[data-state=closed]{color:#d32f2f}
#vtable td{font-size:12px}#vtable tr.lost{color:#d32f2f}#controls button{margin:2px}
"""

_SCRIPT = """
(function(){
const NS='http://www.w3.org/2000/svg',svg=document.querySelector('svg');
const Z=+svg.dataset.zoom;let X0=+svg.dataset.x0,Y0=+svg.dataset.y0,auto=svg.dataset.auto==='1';
function merc(lat,lon){const s=256*Math.pow(2,Z),si=Math.sin(lat*Math.PI/180);
  return [(lon+180)/360*s-X0,(0.5-Math.log((1+si)/(1-si))/(4*Math.PI))*s-Y0];}
const vl=document.getElementById('vehicles'),tl=document.getElementById('trails'),
  bars=document.getElementById('lags'),vt=document.getElementById('vtable'),conn=document.getElementById('conn');
const token=new URLSearchParams(location.search).get('token');
const q=token?'?token='+encodeURIComponent(token):'';
const times=[];window.mavsurvFrameMs=times;window.mavsurvFrames=0;
function el(tag,attrs,parent){const e=document.createElementNS(NS,tag);
  for(const k in attrs)e.setAttribute(k,attrs[k]);parent.appendChild(e);return e;}
function fmt(v,d){return v===null||v===undefined?'?':(typeof v==='number'?v.toFixed(d):String(v));}
function vehicle(v){
  let g=vl.querySelector('[data-sysid="'+v.sysid+'"]');
  if(!g){g=el('g',{'data-kind':'vehicle','data-sysid':v.sysid,'data-name':'vehicle '+v.sysid,class:'vehicle'},vl);
    el('line',{x1:0,y1:0,x2:0,y2:-16},g);el('circle',{r:7},g);el('text',{x:10,y:-8},g);
    el('polyline',{'data-kind':'trail','data-sysid':v.sysid,class:'trail',points:''},tl);}
  if(v.lat_deg!==undefined&&v.lat_deg!==null){
    if(auto){const p=merc(v.lat_deg,v.lon_deg);X0+=p[0]-500;Y0+=p[1]-400;auto=false;}
    const [x,y]=merc(v.lat_deg,v.lon_deg);
    g.setAttribute('transform','translate('+x.toFixed(1)+','+y.toFixed(1)+')');
    g.querySelector('line').setAttribute('transform','rotate('+(v.heading_deg||0)+')');
    g.dataset.lat=v.lat_deg;g.dataset.lon=v.lon_deg;
    tl.querySelector('[data-sysid="'+v.sysid+'"]').setAttribute('points',
      v.trail.map(p=>merc(p[0],p[1]).map(c=>c.toFixed(1)).join(',')).join(' '));}
  g.dataset.lost=v.lost;g.classList.toggle('lost',v.lost);
  g.querySelector('text').textContent=v.sysid+(v.lost?' lost':'');
  let r=vt.querySelector('tr[data-sysid="'+v.sysid+'"]');
  if(!r){r=document.createElement('tr');r.dataset.sysid=v.sysid;vt.appendChild(r);}
  r.className=v.lost?'lost':'';r.dataset.lost=v.lost;
  r.innerHTML='<td>'+v.sysid+'</td><td>'+(v.lost?'LOST':fmt(v.mode))+'</td><td>'+(v.armed?'armed':'disarmed')+
    '</td><td>'+fmt(v.rel_alt_m,1)+' m</td><td>hdg '+fmt(v.heading_deg,0)+'</td><td>item '+fmt(v.current_seq)+
    '</td><td>bat '+fmt(v.battery_pct)+' %</td><td>'+fmt(v.gps_fix)+' ('+fmt(v.satellites)+')</td>';}
function lag(b){
  let d=bars.querySelector('[data-name="'+CSS.escape(b.name)+'"]');
  if(!d){d=document.createElement('div');d.dataset.kind='lag';d.dataset.name=b.name;
    d.innerHTML='<span></span><div class="bar"><div class="fill"></div></div>';bars.appendChild(d);}
  d.dataset.sinceS=b.since_s;d.dataset.plannedS=b.planned_s===null?'':b.planned_s;d.dataset.state=b.state;
  d.className='lag '+b.state;
  const frac=b.planned_s?Math.min(b.since_s/b.planned_s,1):0;
  d.querySelector('.fill').style.width=(frac*100).toFixed(1)+'%';
  d.querySelector('span').textContent=b.name+': '+b.since_s.toFixed(0)+' s'+
    (b.planned_s?' of '+b.planned_s.toFixed(0)+' s planned':' (no plan)');}
function draw(s){const t0=performance.now();s.vehicles.forEach(vehicle);s.targets.forEach(lag);
  document.getElementById('clock').textContent=s.time_s.toFixed(0)+' s';
  times.push(performance.now()-t0);if(times.length>200)times.shift();window.mavsurvFrames++;}
function connect(){const ws=new WebSocket((location.protocol==='https:'?'wss://':'ws://')+location.host+'/ws'+q);
  ws.onopen=()=>{conn.textContent='live';conn.dataset.state='open';};
  ws.onmessage=e=>draw(JSON.parse(e.data));
  ws.onclose=()=>{conn.textContent='reconnecting';conn.dataset.state='closed';setTimeout(connect,1000);};}
connect();
const ctl=document.getElementById('controls');
if(ctl)ctl.addEventListener('click',async e=>{const a=e.target.dataset.action;if(!a)return;
  const sysid=document.getElementById('ctl-sysid').value,seq=document.getElementById('ctl-seq').value;
  const what=a==='goto-item'?'go to item '+seq:a;
  if(!confirm('Send "'+what+'" to vehicle '+sysid+'?'))return;
  const body=new URLSearchParams({sysid:sysid,seq:seq});
  const r=await fetch('/control/'+a+q,{method:'POST',body:body});
  document.getElementById('ctl-result').textContent=await r.text();});
})();
"""


def live_parts(*, control: bool) -> LiveParts:
    """The live layers, the side panel (vehicles, lag bars, controls when ``control``) and the script."""
    controls = ""
    if control:
        buttons = "".join(f'<button data-action="{a}">{a}</button>' for a in CONTROL_ACTIONS)
        controls = ('<div id="controls"><h3>Control</h3>vehicle <input id="ctl-sysid" size="3" value="1"> '
                    f'item <input id="ctl-seq" size="3" value="1"><br>{buttons}<div id="ctl-result"></div></div>')
    aside = ('<p><span id="conn" data-state="closed">connecting</span> · watch time <span id="clock">0 s</span></p>'
             '<h3>Vehicles</h3><table id="vtable"></table><h3>Time since each target was passed</h3>'
             f'<div id="lags"></div>{controls}')
    svg = '<g data-layer="trails" id="trails"></g><g data-layer="vehicles" id="vehicles"></g>'
    return LiveParts(svg=svg, aside=aside, script=_SCRIPT, style=_STYLE)
