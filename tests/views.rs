//! The PNG preview's view transforms against Blender 4.5's own: a chart of a grey ramp and
//! saturated red, green, blue, cyan and orange patches over 8 stops (0.18 · 2^s, s from −4
//! to +4 in eighths of a stop), saved by Blender with its Standard, AgX (exposure 0 and +2)
//! and Khronos PBR Neutral views (`scripts/view_refs.py`, committed in `tests/data/views/`).
//! The bar is 2/255 a channel; 8-bit rounding alone allows 1.

use std::path::PathBuf;

use photonmap::Spectrum;
use photonmap::render::view::{View, ViewTransform};

/// The chart's colours per row, linear Rec.709.
const ROWS: [[f64; 3]; 6] = [
    [1.0, 1.0, 1.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 1.0, 1.0],
    [1.0, 0.5, 0.1],
];
/// Columns of the chart: 8 stops in eighths.
const WIDTH: u32 = 65;

/// The chart's pixel (column i, row r), as `scripts/view_refs.py` writes it.
fn patch(i: u32, r: usize) -> Spectrum {
    let v = 0.18 * (-4.0 + i as f64 / 8.0).exp2();
    let c = ROWS[r];
    Spectrum::new((c[0] * v) as f32, (c[1] * v) as f32, (c[2] * v) as f32)
}

/// Largest channel difference (in 1/255) of our view against Blender's image `name`, per row.
fn worst_per_row(view: View, name: &str) -> Vec<u8> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/views")
        .join(name);
    let blender = image::open(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8();
    assert_eq!(blender.dimensions(), (WIDTH, ROWS.len() as u32));
    (0..ROWS.len())
        .map(|r| {
            (0..WIDTH)
                .map(|i| {
                    let ours = view.encode(patch(i, r));
                    let theirs = blender.get_pixel(i, r as u32).0;
                    (0..3).map(|c| ours[c].abs_diff(theirs[c])).max().unwrap()
                })
                .max()
                .unwrap()
        })
        .collect()
}

#[test]
fn agx_matches_blenders_agx_view_within_2_of_255() {
    for (exposure, name) in [(0.0, "agx.png"), (2.0, "agx+2.png")] {
        let view = View {
            transform: ViewTransform::Agx,
            exposure,
        };
        let worst = worst_per_row(view, name);
        eprintln!("AgX, exposure {exposure}: worst per row (grey, red, green, blue, cyan, orange) {worst:?}");
        assert!(worst.iter().all(|&w| w <= 2), "{name}: {worst:?}");
    }
}

#[test]
fn standard_matches_blenders_standard_view() {
    let worst = worst_per_row(View::default(), "standard.png");
    assert!(worst.iter().all(|&w| w <= 1), "{worst:?}");
}

#[test]
fn pbr_neutral_matches_blenders_on_the_grey_ramp() {
    // Blender applies Khronos PBR Neutral through a 57³ table over log2 [−9, +10] stops; on
    // greys it agrees with the published formula ([`photonmap::render::view::pbr_neutral`],
    // checked at its known points in the unit tests), on saturated darks the table's
    // interpolation across the zero channel moves Blender's up to 7/255 (not asserted).
    let view = View {
        transform: ViewTransform::Neutral,
        exposure: 0.0,
    };
    let worst = worst_per_row(view, "neutral.png");
    eprintln!("PBR Neutral: worst per row {worst:?}");
    assert!(worst[0] <= 2, "{worst:?}");
}

#[test]
fn highlights_roll_off_instead_of_clipping() {
    // The reason for the views: radiance 2 and 8 both clip to white under Standard; AgX and
    // PBR Neutral keep them apart and below white, and keep a saturated highlight coloured.
    for transform in [ViewTransform::Agx, ViewTransform::Neutral] {
        let view = View {
            transform,
            exposure: 0.0,
        };
        let (a, b) = (
            view.encode(Spectrum::splat(2.0)),
            view.encode(Spectrum::splat(8.0)),
        );
        eprintln!("{transform:?}: grey 2 {a:?}, grey 8 {b:?}");
        assert!(a[0] < b[0] && b[0] < 255, "{transform:?}: {a:?} {b:?}");
        let red = view.encode(Spectrum::new(8.0, 0.5, 0.5));
        assert!(red[0] > red[1] + 20, "{transform:?}: {red:?}");
    }
    assert_eq!(View::default().encode(Spectrum::splat(2.0)), [255; 3]);
}
