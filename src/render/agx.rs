//! AgX as Blender 4.5 applies it to an sRGB display (its default view): the image formation of
//! Eary Chow's AgX (after Troy Sobotka's), which Blender bakes into `AgX_Base_sRGB.cube`, a
//! 57³ table indexed by FilmLight E-Gamut in a log2 encoding from −10 to +15 stops around
//! 0.18, read with tetrahedral interpolation, its output a power-2.4 encoding of linear
//! Rec.709 that the display then re-encodes with the sRGB curve.
//!
//! We build the same table from the formation's published steps (once, ~20 ms) rather than
//! ship Blender's file, and read it as OpenColorIO does, so the LUT's own interpolation is
//! reproduced too (the formula alone is 15/255 off Blender on a dark cyan: the table's nodes
//! around a colour at the gamut's edge lie outside it).
//! Each node: E-Gamut → Rec.2020; the Rec.2020 lower guard rail (negatives offset, luminance
//! kept); the inset matrix (rotate [3, −1, −2], inset [0.4, 0.22, 0.13]); the hue recorded;
//! log2 over [−10, +6.5] stops around 0.18; the tunable sigmoid (Jed Smith's: fulcrum
//! (10/16.5, 0.18^(1/2.4)), slope 2.4, toe and shoulder powers 1.5); linearised by the power
//! 2.4; 40% of the sigmoid's hue shift kept (HSV hue mixed 60:40 with the recorded one); the
//! outset matrix (inverse of inset [0.4, 0.22, 0.04]); Rec.2020 → Rec.709; Rec.709's lower
//! guard rail; the power 1/2.4, clamped to [0, 1]. `tests/views.rs` checks the result
//! against an image Blender 4.5 saved with its AgX view.

use std::sync::OnceLock;

use glam::{DMat3, DVec3};

use crate::Spectrum;

/// Nodes along each axis of the table (Blender's `AgX_Base_sRGB.cube`).
const SIZE: usize = 57;
/// The table's input range in stops around middle grey: [−10, +15].
const INPUT_STOPS: (f64, f64) = (-10.0, 15.0);
/// The formation's log2 range in stops around middle grey: [−10, +6.5].
const FORMATION_STOPS: (f64, f64) = (-10.0, 6.5);
/// Middle grey, the log encodings' anchor.
const MIDDLE_GREY: f64 = 0.18;
/// Share of the sigmoid's per-channel hue shift kept.
const HUE_SHIFT: f64 = 0.4;
/// Slope of the sigmoid's straight middle, and its toe's and shoulder's powers.
const SLOPE: f64 = 2.4;
const POWER: f64 = 1.5;
/// The display encoding of the formed image (power 2.4).
const DISPLAY_POWER: f64 = 2.4;

/// A 3 × 3 matrix given by rows, as the formation's scripts write them.
fn rows(r: [[f64; 3]; 3]) -> DMat3 {
    DMat3::from_cols_array_2d(&r).transpose()
}

/// Linear Rec.709 (D65) → CIE XYZ (D65): the inverse of Blender's XYZ → Rec.709 matrix.
fn rec709_to_xyz() -> DMat3 {
    rows([
        [
            3.240_437_356_492_007,
            -1.537_130_540_900_055,
            -0.498_528_824_075_693_3,
        ],
        [
            -0.969_267_498_268_759_7,
            1.876_013_686_297_703_5,
            0.041_556_080_458_799_7,
        ],
        [
            0.055_643_446_387_425_6,
            -0.204_025_970_087_227_2,
            1.057_225_481_361_086_4,
        ],
    ])
    .inverse()
}

/// FilmLight E-Gamut → CIE XYZ (D65).
fn egamut_to_xyz() -> DMat3 {
    rows([
        [0.705_396_850_1, 0.164_041_328_3, 0.081_017_748_65],
        [0.280_130_724_1, 0.820_206_641_5, -0.100_337_365_6],
        [-0.103_781_511_6, -0.072_907_257_03, 1.265_746_519],
    ])
}

/// Rec.2020 (D65) → CIE XYZ (D65).
fn rec2020_to_xyz() -> DMat3 {
    rows([
        [
            0.636_953_506_785_074,
            0.144_619_184_669_233_1,
            0.168_855_853_922_873_4,
        ],
        [
            0.262_698_338_956_556,
            0.678_008_765_772_816_5,
            0.059_292_895_270_627_3,
        ],
        [0.0, 0.028_073_135_847_557, 1.060_827_234_950_570_7],
    ])
}

/// CIE XYZ (D65) → Rec.2020 (D65).
fn xyz_to_rec2020() -> DMat3 {
    rows([
        [
            1.716_663_427_795_880_5,
            -0.355_673_319_730_139_9,
            -0.253_368_087_890_247_8,
        ],
        [
            -0.666_673_836_198_886_9,
            1.616_455_739_824_698_1,
            0.015_768_297_096_133_7,
        ],
        [
            0.017_642_481_784_977_2,
            -0.042_776_976_382_753_2,
            0.942_243_281_018_430_8,
        ],
    ])
}

/// CIE XYZ (D65) → Rec.709 (D65), as the formation's scripts write it.
fn xyz_to_rec709() -> DMat3 {
    rows([
        [
            3.241_003_232_976_358_7,
            -1.537_398_969_488_785_5,
            -0.498_615_881_996_362_9,
        ],
        [
            -0.969_224_252_202_516_4,
            1.875_929_983_695_176,
            0.041_554_226_340_084_7,
        ],
        [
            0.055_639_419_851_975_5,
            -0.204_011_206_123_909_9,
            1.057_148_977_187_533_3,
        ],
    ])
}

/// Rec.2020 luminance weights the guard rails use (CIE 2015 observer, 6504 K).
const LUMINANCE: DVec3 = DVec3::new(
    0.265_818_037_025_044_9,
    0.598_469_860_453_65,
    0.135_712_102_521_305_2,
);

/// The inset matrix: rotate [3, −1, −2], inset [0.4, 0.22, 0.13].
fn inset() -> DMat3 {
    rows([
        [
            0.856_627_153_315_983,
            0.095_121_240_538_158_8,
            0.048_251_606_145_858_3,
        ],
        [
            0.137_318_972_929_847,
            0.761_241_990_602_591,
            0.101_439_036_467_562,
        ],
        [
            0.111_898_212_999_95,
            0.076_799_418_603_190_3,
            0.811_302_368_396_859,
        ],
    ])
}

/// The outset matrix: the inverse of rotate [0, 0, 0], inset [0.4, 0.22, 0.04].
fn outset() -> DMat3 {
    rows([
        [
            0.899_796_955_911_611,
            0.087_199_619_202_835_1,
            0.013_003_424_885_555,
        ],
        [
            0.111_420_988_957_48,
            0.875_575_586_156_966,
            0.013_003_424_885_554_8,
        ],
        [
            0.111_420_988_957_48,
            0.087_199_619_202_834_9,
            0.801_379_391_839_686,
        ],
    ])
    .inverse()
}

/// Largest component.
fn max3(c: DVec3) -> f64 {
    c.max_element()
}

/// The lower guard rail: offsets a colour with a negative component to none, then scales it
/// so its luminance (of the offset colour and its opponent) does not grow. `to_2020` takes
/// the colour to Rec.2020 for the luminance; `soft` blends the compensated luminance as the
/// Rec.709 rail does (weight Y^0.08), the Rec.2020 rail takes it whole.
fn lower_guard_rail(rgb: DVec3, to_2020: DMat3, soft: bool) -> DVec3 {
    let y = |c: DVec3| (to_2020 * c).dot(LUMINANCE);
    let compensated = |c: DVec3, lum: f64| {
        let opponent = DVec3::splat(max3(c)) - c;
        max3(opponent) - y(opponent) + lum
    };
    // Linear blend (1 − a) x + a y; a NaN weight (a negative luminance) leaves NaN, which no
    // comparison below accepts, as in the scripts.
    let blend = |lum: f64, comp: f64| {
        let a = lum.powf(0.08).clamp(0.0, 1.0);
        (1.0 - a) * comp + a * lum
    };
    let y0 = y(rgb);
    let target = if soft {
        blend(y0, compensated(rgb, y0))
    } else {
        compensated(rgb, y0)
    };
    let offset = rgb + DVec3::splat((-rgb.min_element()).max(0.0));
    let y1 = y(offset);
    let reached = if soft {
        blend(y1, compensated(offset, y1))
    } else {
        compensated(offset, y1)
    };
    let ratio = if reached > target { target / reached } else { 1.0 };
    offset * ratio
}

/// HSV of a colour (hue in [0, 1)), as colour-science computes it.
fn rgb_to_hsv(c: DVec3) -> DVec3 {
    let (max, min) = (max3(c), c.min_element());
    let delta = max - min;
    let s = if max == 0.0 { 0.0 } else { delta / max };
    if delta == 0.0 {
        return DVec3::new(0.0, s, max);
    }
    let h = if max == c.x {
        (c.y - c.z) / delta
    } else if max == c.y {
        2.0 + (c.z - c.x) / delta
    } else {
        4.0 + (c.x - c.y) / delta
    };
    DVec3::new((h / 6.0).rem_euclid(1.0), s, max)
}

/// The colour of an HSV triple.
fn hsv_to_rgb(hsv: DVec3) -> DVec3 {
    let (h, s, v) = (hsv.x, hsv.y, hsv.z);
    let sector = (h * 6.0).floor();
    let f = h * 6.0 - sector;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f)));
    match (sector as i64).rem_euclid(6) {
        0 => DVec3::new(v, t, p),
        1 => DVec3::new(q, v, p),
        2 => DVec3::new(p, v, t),
        3 => DVec3::new(p, q, v),
        4 => DVec3::new(t, p, v),
        _ => DVec3::new(v, p, q),
    }
}

/// The tunable sigmoid on a normalised log2 value: straight through the fulcrum with
/// [`SLOPE`], bending into (0, 0) and (1, 1) with power [`POWER`].
fn sigmoid(x: f64) -> f64 {
    let (lo, hi) = FORMATION_STOPS;
    let (px, py) = (-lo / (hi - lo), MIDDLE_GREY.powf(1.0 / DISPLAY_POWER));
    // Scale of the bend between the fulcrum and a limit (lx, ly).
    let scale = |lx: f64, ly: f64, tx: f64, ty: f64| {
        let run = SLOPE * (lx - tx);
        (run.powf(-POWER) * ((run / (ly - ty)).powf(POWER) - 1.0)).powf(-1.0 / POWER)
    };
    let bend = |scale: f64| {
        let u = SLOPE * (x - px) / scale;
        scale * u / (1.0 + u.powf(POWER)).powf(1.0 / POWER) + py
    };
    if x < px {
        bend(-scale(1.0, 1.0, 1.0 - px, 1.0 - py))
    } else {
        bend(scale(1.0, 1.0, px, py))
    }
}

/// The formed image of one linear Rec.2020 colour, as linear Rec.709 in the display's power
/// 2.4 encoding, clamped to [0, 1].
fn form(rec2020: DVec3) -> DVec3 {
    let identity = DMat3::IDENTITY;
    let c = inset() * lower_guard_rail(rec2020, identity, false);
    let hue = rgb_to_hsv(c).x;
    let (lo, hi) = FORMATION_STOPS;
    let log = c.max(DVec3::splat(1e-30)) / MIDDLE_GREY;
    let log = (DVec3::new(log.x.log2(), log.y.log2(), log.z.log2()) - lo) / (hi - lo);
    let c = DVec3::new(sigmoid(log.x), sigmoid(log.y), sigmoid(log.z))
        .max(DVec3::ZERO)
        .powf(DISPLAY_POWER);
    let mut hsv = rgb_to_hsv(c);
    hsv.x = (1.0 - HUE_SHIFT) * hue + HUE_SHIFT * hsv.x;
    let c = outset() * hsv_to_rgb(hsv);
    let rec709 = xyz_to_rec709() * rec2020_to_xyz() * c;
    let to_2020 = xyz_to_rec2020() * rec709_to_xyz();
    let c = lower_guard_rail(rec709, to_2020, true);
    let encode = |v: f64| {
        if v.is_nan() {
            0.0
        } else {
            v.max(0.0).powf(1.0 / DISPLAY_POWER).min(1.0)
        }
    };
    DVec3::new(encode(c.x), encode(c.y), encode(c.z))
}

/// The table and the matrix into its input space.
struct Table {
    /// Linear Rec.709 → E-Gamut.
    to_input: DMat3,
    /// Node (r, g, b) at `(r · SIZE + g) · SIZE + b`.
    nodes: Vec<[f32; 3]>,
}

/// The table, built on first use.
fn table() -> &'static Table {
    static TABLE: OnceLock<Table> = OnceLock::new();
    TABLE.get_or_init(|| {
        let to_2020 = xyz_to_rec2020() * egamut_to_xyz();
        let (lo, hi) = INPUT_STOPS;
        let decode = |i: usize| MIDDLE_GREY * (lo + (hi - lo) * i as f64 / (SIZE - 1) as f64).exp2();
        let mut nodes = Vec::with_capacity(SIZE * SIZE * SIZE);
        for r in 0..SIZE {
            for g in 0..SIZE {
                for b in 0..SIZE {
                    let c = form(to_2020 * DVec3::new(decode(r), decode(g), decode(b)));
                    nodes.push([c.x as f32, c.y as f32, c.z as f32]);
                }
            }
        }
        Table {
            to_input: egamut_to_xyz().inverse() * rec709_to_xyz(),
            nodes,
        }
    })
}

/// AgX of a linear Rec.709 colour: linear Rec.709 for the display (before its sRGB curve),
/// in [0, 1].
pub fn agx(linear: Spectrum) -> Spectrum {
    let t = table();
    let (lo, hi) = INPUT_STOPS;
    let e = t.to_input * linear.as_dvec3();
    let index = |v: f64| {
        let v = if v.is_nan() { 0.0 } else { v }.max(1e-30);
        ((v / MIDDLE_GREY).log2() - lo) / (hi - lo)
    };
    let p = DVec3::new(index(e.x), index(e.y), index(e.z)).clamp(DVec3::ZERO, DVec3::ONE) * (SIZE - 1) as f64;
    let i = p.floor().min(DVec3::splat((SIZE - 2) as f64));
    let f = p - i;
    let (i0, i1, i2) = (i.x as usize, i.y as usize, i.z as usize);
    let node = |dr: usize, dg: usize, db: usize| {
        let n = t.nodes[((i0 + dr) * SIZE + i1 + dg) * SIZE + i2 + db];
        DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64)
    };
    let (fr, fg, fb) = (f.x, f.y, f.z);
    let (c000, c111) = (node(0, 0, 0), node(1, 1, 1));
    // Tetrahedral interpolation, as OpenColorIO reads a 3D LUT.
    let c = if fr > fg {
        if fg > fb {
            (1.0 - fr) * c000 + (fr - fg) * node(1, 0, 0) + (fg - fb) * node(1, 1, 0) + fb * c111
        } else if fr > fb {
            (1.0 - fr) * c000 + (fr - fb) * node(1, 0, 0) + (fb - fg) * node(1, 0, 1) + fg * c111
        } else {
            (1.0 - fb) * c000 + (fb - fr) * node(0, 0, 1) + (fr - fg) * node(1, 0, 1) + fg * c111
        }
    } else if fb > fg {
        (1.0 - fb) * c000 + (fb - fg) * node(0, 0, 1) + (fg - fr) * node(0, 1, 1) + fr * c111
    } else if fb > fr {
        (1.0 - fg) * c000 + (fg - fb) * node(0, 1, 0) + (fb - fr) * node(0, 1, 1) + fr * c111
    } else {
        (1.0 - fg) * c000 + (fg - fr) * node(0, 1, 0) + (fr - fb) * node(1, 1, 0) + fb * c111
    };
    c.max(DVec3::ZERO).powf(DISPLAY_POWER).min(DVec3::ONE).as_vec3()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn middle_grey_meets_the_fulcrum_and_the_limits_hold() {
        // At the fulcrum the sigmoid gives 0.18^(1/2.4): middle grey comes out as 0.18 before
        // the outset; the ends of the range reach 0 and 1.
        let (lo, hi) = FORMATION_STOPS;
        assert!((sigmoid(-lo / (hi - lo)) - 0.18_f64.powf(1.0 / 2.4)).abs() < 1e-12);
        assert!(sigmoid(0.0).abs() < 1e-3 && (sigmoid(1.0) - 1.0).abs() < 1e-3);
        // Slope 2.4 through the fulcrum.
        let x = -lo / (hi - lo);
        assert!(((sigmoid(x + 1e-6) - sigmoid(x - 1e-6)) / 2e-6 - SLOPE).abs() < 1e-3);
    }

    #[test]
    fn hsv_round_trips() {
        for c in [
            DVec3::new(0.2, 0.5, 0.9),
            DVec3::new(0.9, 0.1, 0.4),
            DVec3::new(0.3, 0.3, 0.1),
        ] {
            assert!((hsv_to_rgb(rgb_to_hsv(c)) - c).abs().max_element() < 1e-12);
        }
    }

    #[test]
    fn the_guard_rail_leaves_a_colour_without_negatives_alone() {
        let c = DVec3::new(0.2, 0.01, 0.7);
        assert_eq!(lower_guard_rail(c, DMat3::IDENTITY, false), c);
        let c = lower_guard_rail(DVec3::new(-0.1, 0.5, 0.2), DMat3::IDENTITY, false);
        assert!(c.min_element() >= 0.0);
    }
}
