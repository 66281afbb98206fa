//! Dynamic Map Scaling (paper, "Dynamic Map Scaling", Eqs. 3–5): the MLLM picks a region
//! centre p_center; the sub-map M_t,sub is the largest edge-aligned rectangle centred on it
//! inside the map view; its zoom factor f_scale comes from how much the text boxes inside
//! overlap their nearest neighbours, and the zoomed view is a real re-render (AVPG).

use crate::geometry::WorldPoint;
use crate::prompting::avpg::{iou, Layout, View};
use serde::{Deserialize, Serialize};

/// The largest zoom DMS applies (the paper bounds f_scale by 5).
pub const MAX_SCALE: f64 = 5.0;

/// One zoom decision.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Zoom {
    /// p_center, world metres (clamped into the full view).
    pub center: WorldPoint,
    /// M_t,sub: the largest edge-aligned rectangle centred on p_center inside the view.
    pub region: View,
    /// f_scale ∈ [1, 5].
    pub scale: f64,
    /// The view actually rendered: the full view shrunk by f_scale around p_center,
    /// shifted to stay inside the full view.
    pub view: View,
}

/// M_t,sub: the largest rectangle with edges parallel to the view's, centred on `center`
/// (moved inside the view first), inside `full`.
pub fn sub_region(full: &View, center: WorldPoint) -> View {
    let c = WorldPoint::new(center.x.clamp(full.min.x, full.max.x), center.y.clamp(full.min.y, full.max.y));
    let hw = (c.x - full.min.x).min(full.max.x - c.x);
    let hh = (c.y - full.min.y).min(full.max.y - c.y);
    View { min: WorldPoint::new(c.x - hw, c.y - hh), max: WorldPoint::new(c.x + hw, c.y + hh) }
}

/// f_scale (Eqs. 3–5): for every text box in `region`, its nearest neighbour by text-box
/// centre (Eq. 3), f_i = 1 / (1 − IoU) (Eq. 4), and the maximum (Eq. 5), bounded to [1, 5].
/// A key-area marker in the region counts too, as the square around its disc at its key
/// area against the nearest text box: the AVPG moves a disc off a label it would cover, so a
/// marker crowding labels is a reason to zoom as crowded labels are.
pub fn scale_factor(layout: &Layout, region: &View) -> f64 {
    let within =
        |p: WorldPoint| p.x >= region.min.x && p.x <= region.max.x && p.y >= region.min.y && p.y <= region.max.y;
    let inside: Vec<_> = layout.text_boxes.iter().filter(|b| within(b.world)).collect();
    let f_of = |o: f64| if o >= 1.0 - 1.0 / MAX_SCALE { MAX_SCALE } else { 1.0 / (1.0 - o) };
    let r = crate::prompting::avpg::MARKER_RADIUS + 1.0;
    let mut f: f64 = 1.0;
    for m in layout.markers.iter().filter(|m| within(m.world)) {
        let (x, y) = m.anchor;
        let disc = [x - r, y - r, x + r, y + r];
        let nn = inside.iter().min_by(|p, q| {
            let (px, py) = p.center();
            let (qx, qy) = q.center();
            (px - x).hypot(py - y).total_cmp(&(qx - x).hypot(qy - y))
        });
        if let Some(b) = nn {
            f = f.max(f_of(iou(&disc, &b.rect)));
        }
    }
    for (i, a) in inside.iter().enumerate() {
        let (ax, ay) = a.center();
        let nn = inside
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .min_by(|(_, p), (_, q)| {
                let (px, py) = p.center();
                let (qx, qy) = q.center();
                (px - ax).hypot(py - ay).total_cmp(&(qx - ax).hypot(qy - ay))
            })
            .map(|(_, b)| *b);
        if let Some(b) = nn {
            f = f.max(f_of(iou(&a.rect, &b.rect)));
        }
    }
    f.clamp(1.0, MAX_SCALE)
}

/// The whole DMS step on a rendered full view: region, f_scale and the view to re-render.
pub fn zoom(layout: &Layout, center: WorldPoint) -> Zoom {
    let full = layout.view;
    let region = sub_region(&full, center);
    let scale = scale_factor(layout, &region);
    let c = region.center();
    let (w, h) = (full.width() / scale, full.height() / scale);
    let cx = clamp_or_mid(c.x, full.min.x + w / 2.0, full.max.x - w / 2.0);
    let cy = clamp_or_mid(c.y, full.min.y + h / 2.0, full.max.y - h / 2.0);
    Zoom { center: c, region, scale, view: View::centered(WorldPoint::new(cx, cy), w, h) }
}

/// `v` clamped to `[lo, hi]`, or their midpoint when rounding made `lo > hi`.
fn clamp_or_mid(v: f64, lo: f64, hi: f64) -> f64 {
    if lo > hi {
        (lo + hi) / 2.0
    } else {
        v.clamp(lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::category::Category;
    use crate::perception::map::{MapConfig, TopViewMap};
    use crate::prompting::avpg::TextBox;

    fn layout(boxes: &[[f64; 4]]) -> Layout {
        let map = TopViewMap::new(MapConfig::default(), WorldPoint::new(0.0, 0.0));
        let view = View { min: WorldPoint::new(-5.0, -5.0), max: WorldPoint::new(5.0, 5.0) };
        let mut l = Layout {
            view,
            width: 1000,
            height: 1000,
            scale: 100.0,
            map: map.geometry,
            grid_spacing: 1.0,
            text_boxes: vec![],
            markers: vec![],
            agent: (500.0, 500.0),
            drawn: crate::prompting::avpg::AvpgOptions::default(),
        };
        for (i, r) in boxes.iter().enumerate() {
            let world = l.pixel_to_world(((r[0] + r[2]) / 2.0, (r[1] + r[3]) / 2.0));
            l.text_boxes.push(TextBox { object_id: i as u32 + 1, category: Category::Chair, rect: *r, world });
        }
        l
    }

    #[test]
    fn scale_is_one_apart_five_identical_and_one_over_one_minus_iou_between() {
        let apart = layout(&[[100.0, 100.0, 160.0, 120.0], [300.0, 300.0, 360.0, 320.0]]);
        assert_eq!(scale_factor(&apart, &apart.view), 1.0);
        let same = layout(&[[100.0, 100.0, 160.0, 120.0], [100.0, 100.0, 160.0, 120.0]]);
        assert_eq!(scale_factor(&same, &same.view), 5.0);
        // Shifted by a third of the width: IoU = 40·20 / (2·60·20 − 40·20) = 0.5 → f = 2.
        let half = layout(&[[100.0, 100.0, 160.0, 120.0], [120.0, 100.0, 180.0, 120.0]]);
        assert!((scale_factor(&half, &half.view) - 2.0).abs() < 1e-9);
        // Boxes outside the region do not count.
        let region = View { min: WorldPoint::new(2.0, 2.0), max: WorldPoint::new(4.0, 4.0) };
        assert_eq!(scale_factor(&same, &region), 1.0);
    }

    #[test]
    fn the_region_is_centred_and_the_zoom_stays_inside() {
        let l = layout(&[[100.0, 100.0, 160.0, 120.0], [110.0, 100.0, 170.0, 120.0]]);
        let r = sub_region(&l.view, WorldPoint::new(3.0, -1.0));
        assert_eq!(r.min, WorldPoint::new(1.0, -5.0));
        assert_eq!(r.max, WorldPoint::new(5.0, 3.0));
        // Boxes near the top-left: pick the centre there; the zoomed view keeps the full
        // view's aspect, is f times smaller, and lies inside it.
        let z = zoom(&l, l.text_boxes[0].world);
        assert!(z.scale > 1.0);
        assert!((z.view.width() - 10.0 / z.scale).abs() < 1e-9);
        assert!(z.view.min.x >= l.view.min.x - 1e-9 && z.view.max.y <= l.view.max.y + 1e-9);
    }
}
