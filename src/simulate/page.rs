//! What the report page and the diff page share: one self-contained HTML document
//! (styles, images and script inline, nothing fetched), escaping, the numbers of axes,
//! and the page's own check: a script that runs when the page has loaded, confirms that
//! every image decoded, gives the FIFO charts a readout under the pointer, and says so
//! in `#page-status` (`data-status="ok"`, or `"error"` with what failed). A browser test
//! reads that element.

use std::fmt::Write as _;

/// `s` with the characters HTML gives meaning to escaped (for text and attributes).
pub(super) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Standard base64 with padding (RFC 4648 §4).
pub(super) fn base64(bytes: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// An RGB8 image as a `data:` URI of a PNG (empty when encoding fails).
pub(super) fn png_data_uri(w: u32, h: u32, rgb: &[u8]) -> String {
    let mut buf = Vec::new();
    let enc = image::codecs::png::PngEncoder::new(&mut buf);
    use image::ImageEncoder;
    if enc
        .write_image(rgb, w, h, image::ExtendedColorType::Rgb8)
        .is_err()
    {
        return String::new();
    }
    format!("data:image/png;base64,{}", base64(&buf))
}

/// A count on an axis: `0`, `500`, `250k`, `1.5M`.
pub(super) fn si(v: f64) -> String {
    let a = v.abs();
    let trim = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if a >= 1e9 {
        trim(format!("{:.2}", v / 1e9)) + "G"
    } else if a >= 1e6 {
        trim(format!("{:.2}", v / 1e6)) + "M"
    } else if a >= 1e3 {
        trim(format!("{:.2}", v / 1e3)) + "k"
    } else {
        trim(format!("{v:.2}"))
    }
}

/// Round tick values from 0 to at most `max`, about `n` of them, on a 1-2-5 step.
pub(super) fn ticks(max: f64, n: usize) -> Vec<f64> {
    if !(max > 0.0 && max.is_finite()) {
        return vec![0.0];
    }
    let raw = max / n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    (0..)
        .map(|k| k as f64 * step)
        .take_while(|t| *t <= max * (1.0 + 1e-9))
        .collect()
}

/// The page's style: black on white, sans-serif, tables with right-aligned numbers.
const STYLE: &str = "body{font-family:system-ui,'DejaVu Sans',sans-serif;margin:1.5em 2em;\
max-width:1200px;color:#1a1a1a;background:#fff;line-height:1.4}\
h1{font-size:1.6em;margin:0 0 .2em}h2{font-size:1.25em;margin:1.6em 0 .4em;\
border-bottom:1px solid #ddd;padding-bottom:.2em}\
.lead{font-size:1.05em;margin:.2em 0 .8em}\
.cards{display:flex;flex-wrap:wrap;gap:.6em;margin:.6em 0}\
.card{border:1px solid #d0d7de;border-radius:6px;padding:.4em .8em;min-width:9em}\
.card .k{font-size:.8em;color:#555}.card .v{font-size:1.25em;font-weight:600}\
figure{display:inline-block;margin:0 1em 1em 0;vertical-align:top}\
figcaption{font-size:.9em;color:#333}\
img{image-rendering:pixelated;border:1px solid #ccc}\
table{border-collapse:collapse;margin:.4em 0}\
td,th{padding:2px 10px;border-bottom:1px solid #eee;text-align:right;vertical-align:top}\
td:first-child,th:first-child{text-align:left}th{background:#f4f6f8}\
td.l,th.l{text-align:left}\
code,pre,.mono{font-family:'DejaVu Sans Mono',monospace;font-size:.92em}\
pre{background:#f6f8fa;padding:.8em;overflow:auto;border:1px solid #e1e4e8}\
.flag{color:#b3261e;font-weight:600}.ok{color:#1b6e3a}.muted{color:#666}\
.better{color:#1b6e3a}.worse{color:#b3261e}\
ul.why{margin:.3em 0;padding-left:1.2em}ul.why li{margin:.15em 0}\
.chart-title{margin:.8em 0 0;font-size:.95em}\
#page-status{font-size:.85em;color:#666;margin-top:2em}";

/// The page's script (see the module text).
const SCRIPT: &str = r#"(function(){
var st=document.getElementById('page-status');
function fail(m){st.setAttribute('data-status','error');st.textContent='The page\u2019s script failed: '+m;}
window.addEventListener('error',function(e){fail(e.message||'error');});
function readout(svg){
  var bins=svg.getAttribute('data-occ').split(';').map(function(b){return b.split(',').map(Number);});
  var x0=+svg.getAttribute('data-x0'),w=+svg.getAttribute('data-w'),per=+svg.getAttribute('data-bin-cycles');
  var line=svg.querySelector('.cursor'),text=svg.querySelector('.readout');
  if(!line||!text||!bins.length){return;}
  svg.addEventListener('mousemove',function(ev){
    var r=svg.getBoundingClientRect(),vb=svg.viewBox.baseVal;
    var x=(ev.clientX-r.left)*(vb&&vb.width?vb.width/r.width:1);
    var k=Math.floor((x-x0)/w*bins.length);
    if(k<0||k>=bins.length){line.setAttribute('visibility','hidden');text.textContent='';return;}
    var b=bins[k],xc=x0+(k+0.5)*w/bins.length;
    line.setAttribute('x1',xc);line.setAttribute('x2',xc);line.setAttribute('visibility','visible');
    text.textContent='cycles '+Math.round(k*per)+'\u2013'+Math.round((k+1)*per)+': occupancy '+b[0]+'\u2013'+b[1]+', mean '+b[2];
  });
  svg.addEventListener('mouseleave',function(){line.setAttribute('visibility','hidden');text.textContent='';});
}
window.addEventListener('load',function(){
  try{
    var imgs=Array.prototype.slice.call(document.images);
    var bad=imgs.filter(function(i){return !(i.complete&&i.naturalWidth>0);});
    if(bad.length){fail(bad.length+' of '+imgs.length+' images did not decode');return;}
    var occ=document.querySelectorAll('svg[data-occ]');
    for(var i=0;i<occ.length;i++){readout(occ[i]);}
    var n=document.querySelectorAll('svg').length;
    st.setAttribute('data-status','ok');
    st.setAttribute('data-images',String(imgs.length));
    st.setAttribute('data-charts',String(n));
    st.textContent='Page checked by its script: '+imgs.length+' images decoded, '+n+' charts, '+occ.length+' with a readout under the pointer.';
  }catch(e){fail(e.message);}
});
})();"#;

/// A whole page: `title`, then `body` (the sections), then the status line and script.
pub(super) fn document(title: &str, body: &str) -> String {
    let mut o = String::with_capacity(body.len() + STYLE.len() + SCRIPT.len() + 512);
    let _ = write!(
        o,
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">\
<meta name=\"viewport\" content=\"width=device-width\"><title>{}</title><style>{STYLE}</style>\
</head><body>",
        esc(title)
    );
    o += body;
    o += "<p id=\"page-status\" data-status=\"unchecked\">This page\u{2019}s script has not \
run: the charts have no readout under the pointer.</p><script>";
    o += SCRIPT;
    o += "</script></body></html>\n";
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn ticks_round_and_counts_shorten() {
        assert_eq!(ticks(3_702_183.0, 6), [0.0, 1e6, 2e6, 3e6]);
        assert_eq!(ticks(8.0, 4), [0.0, 2.0, 4.0, 6.0, 8.0]);
        assert_eq!(si(1_500_000.0), "1.5M");
        assert_eq!(si(250_000.0), "250k");
        assert_eq!(si(0.0), "0");
        assert_eq!(esc("<a&\"b\">"), "&lt;a&amp;&quot;b&quot;&gt;");
    }
}
