//! Where a key-area marker's disc goes: on its key area unless that would cover a text box
//! or another disc, else at the nearest free spot (joined to the key area by a leader line).

/// Radius of a key-area marker's disc, pixels (its white ring reaches 1 px further).
pub const MARKER_RADIUS: f64 = 13.0;

/// Space kept between a marker's disc and a text box or another disc, pixels.
const MARKER_GAP: f64 = 2.0;

/// Whether a marker disc centred at `p` covers the box `r` (`[x0, y0, x1, y1]`) or comes
/// within `MARKER_GAP` (2 px) of it.
pub fn disc_covers(p: (f64, f64), r: &[f64; 4]) -> bool {
    let dx = p.0 - p.0.clamp(r[0], r[2]);
    let dy = p.1 - p.1.clamp(r[1], r[3]);
    (dx * dx + dy * dy).sqrt() < MARKER_RADIUS + 1.0 + MARKER_GAP
}

/// Where a marker disc of a key area at pixel `anchor` is drawn: at `anchor` when it
/// covers no text box of `boxes` and no disc of `discs` (centres), else at the nearest
/// spot that does neither and lies inside the image, searched on rings 3 px apart (16
/// directions each, up to 150 px out); at `anchor` when no such spot exists.
pub fn place_disc(anchor: (f64, f64), boxes: &[[f64; 4]], discs: &[(f64, f64)], (w, h): (u32, u32)) -> (f64, f64) {
    let reach = MARKER_RADIUS + 1.0;
    let free = |p: (f64, f64)| {
        !boxes.iter().any(|r| disc_covers(p, r))
            && !discs.iter().any(|d| ((p.0 - d.0).powi(2) + (p.1 - d.1).powi(2)).sqrt() < 2.0 * reach + MARKER_GAP)
    };
    let inside =
        |p: (f64, f64)| p.0 >= reach && p.1 >= reach && p.0 <= f64::from(w) - reach && p.1 <= f64::from(h) - reach;
    // A key area outside the image (a zoomed view) keeps its place: moving its disc in would
    // show a marker the view does not hold.
    if free(anchor) || !inside(anchor) {
        return anchor;
    }
    for ring in 1..=50 {
        let d = 3.0 * f64::from(ring);
        for k in 0..16 {
            let a = f64::from(k) * std::f64::consts::PI / 8.0;
            let p = (anchor.0 + d * a.cos(), anchor.1 + d * a.sin());
            if inside(p) && free(p) {
                return p;
            }
        }
    }
    anchor
}
