//! What a render measured: stage wall times, photon counts, bytes per photon, settings.

use std::any::TypeId;
use std::time::Duration;

use bevy_ecs::prelude::Resource;
use bevy_ecs::schedule::{InternedSystemSet, SystemSet};
use serde::Serialize;

/// What a stage's time is keyed by: the system's identity (its type) and the set it runs
/// in. Names are for display only.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct StageKey {
    /// The system's type ([`bevy_ecs::system::System::system_type`]).
    pub system: TypeId,
    /// The set it was added to.
    pub set: InternedSystemSet,
}

/// When the render began (its world prepared): the EXR header's `renderSeconds` counts from
/// here. A resource.
#[derive(Resource, Clone, Copy, Debug)]
pub struct RenderClock(pub std::time::Instant);

/// Wall time of every stage that ran, in the order they first ran. Every system added to a
/// render set is timed by a wrapper (`pipeline::stage::Timed`), so a stage swapped in is
/// reported like the shipped ones.
#[derive(Resource, Default, Clone, Debug, Serialize)]
pub struct StageTimes {
    /// (stage name, seconds), as the report prints them.
    #[serde(serialize_with = "keyed::seconds")]
    pub stages: Vec<(String, f64)>,
    /// The key of each entry of `stages`.
    #[serde(skip)]
    pub keys: Vec<StageKey>,
}

impl StageTimes {
    /// Adds `elapsed` to `key`'s entry (a stage run once per camera tile or per progressive
    /// pass sums its runs), or records it under `name` if the stage has none yet.
    pub fn record(&mut self, key: StageKey, name: &str, elapsed: Duration) {
        match self.keys.iter().position(|k| *k == key) {
            Some(i) => self.stages[i].1 += elapsed.as_secs_f64(),
            None => {
                self.stages.push((name.to_string(), elapsed.as_secs_f64()));
                self.keys.push(key);
            }
        }
    }

    /// Seconds of the stages in `set`.
    pub fn in_set(&self, set: impl SystemSet) -> f64 {
        let set = set.intern();
        self.keys
            .iter()
            .zip(&self.stages)
            .filter(|(k, _)| k.set == set)
            .map(|(_, (_, t))| t)
            .sum()
    }

    /// Seconds of the entry named `name`, if one ran (for tests and tools that read names).
    pub fn named(&self, name: &str) -> Option<f64> {
        self.stages.iter().find(|(n, _)| n == name).map(|(_, t)| *t)
    }
}

/// Serde writers for the report's named lists: each is written as a JSON object keyed by
/// name (`stages.final_gather.seconds`, `effects.caustics.on`), so `jq .stages.final_gather`
/// reads it; held as ordered lists, written in their order.
pub mod keyed {
    use serde::Serialize;
    use serde::Serializer;
    use serde::ser::SerializeMap;

    /// Two named fields of one entry.
    struct Two<'a, A, B>([&'static str; 2], &'a A, &'a B);

    impl<A: Serialize, B: Serialize> Serialize for Two<'_, A, B> {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            let mut m = s.serialize_map(Some(2))?;
            m.serialize_entry(self.0[0], self.1)?;
            m.serialize_entry(self.0[1], self.2)?;
            m.end()
        }
    }

    /// `(name, value)` as `{name: value}`.
    pub fn values<T: Serialize, S: Serializer>(v: &[(String, T)], s: S) -> Result<S::Ok, S::Error> {
        s.collect_map(v.iter().map(|(n, x)| (n, x)))
    }

    /// `(name, seconds)` as `{name: {"seconds": t}}`.
    pub fn seconds<S: Serializer>(v: &[(String, f64)], s: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Seconds {
            seconds: f64,
        }
        s.collect_map(v.iter().map(|(n, t)| (n, Seconds { seconds: *t })))
    }

    /// `(name, "on: why" | "off: why" | a note)` as `{name: {"on": bool, "reason": why}}`
    /// (`on` left out for a note that is neither; spaces in names as `_`, so
    /// `jq .stats.effects.indirect_diffuse` reads them).
    pub fn effects<S: Serializer>(v: &[(String, String)], s: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Effect<'a> {
            #[serde(skip_serializing_if = "Option::is_none")]
            on: Option<bool>,
            reason: &'a str,
        }
        s.collect_map(v.iter().map(|(n, why)| {
            let e = match (why.strip_prefix("on: "), why.strip_prefix("off: ")) {
                (Some(r), _) => Effect {
                    on: Some(true),
                    reason: r,
                },
                (_, Some(r)) => Effect {
                    on: Some(false),
                    reason: r,
                },
                _ => Effect {
                    on: None,
                    reason: why,
                },
            };
            (n.replace(' ', "_"), e)
        }))
    }

    /// `(name, a, b)` as `{name: {A: a, B: b}}`, the field names given.
    fn two<A: Serialize, B: Serialize, S: Serializer>(
        v: &[(String, A, B)],
        names: [&'static str; 2],
        s: S,
    ) -> Result<S::Ok, S::Error> {
        s.collect_map(v.iter().map(|(n, a, b)| (n, Two(names, a, b))))
    }

    /// Photon power statistics: `{map: {"mean": W, "variance": W²}}`.
    pub fn power<S: Serializer>(v: &[(String, f64, f64)], s: S) -> Result<S::Ok, S::Error> {
        two(v, ["mean", "variance"], s)
    }

    /// Light coverage: `{light: {"global": share, "caustic": share}}`.
    pub fn coverage<S: Serializer>(v: &[(String, f64, f64)], s: S) -> Result<S::Ok, S::Error> {
        two(v, ["global", "caustic"], s)
    }

    /// Searches: `{estimate: {"run": n, "skipped": n}}`.
    pub fn searches<S: Serializer>(v: &[(String, u64, u64)], s: S) -> Result<S::Ok, S::Error> {
        two(v, ["run", "skipped"], s)
    }

    /// Photon maps: `{map: {"photons": n, "bytes": n}}`.
    pub fn maps<S: Serializer>(v: &[(String, usize, usize)], s: S) -> Result<S::Ok, S::Error> {
        two(v, ["photons", "bytes"], s)
    }
}

/// Counters the stages fill in for the report.
#[derive(Resource, Default, Clone, Debug, Serialize)]
pub struct RenderStats {
    /// Emission samples per map (including skipped directions), by map name.
    #[serde(serialize_with = "keyed::values")]
    pub emitted: Vec<(String, u64)>,
    /// Photons stored per map, by map name.
    #[serde(serialize_with = "keyed::values")]
    pub stored: Vec<(String, u64)>,
    /// Ray segments traced per photon pass, by map name.
    #[serde(serialize_with = "keyed::values")]
    pub photon_segments: Vec<(String, u64)>,
    /// Mean and variance of the stored photons' power (sum of channels, W), by map name.
    #[serde(serialize_with = "keyed::power")]
    pub photon_power: Vec<(String, f64, f64)>,
    /// Each light's coverage: the share of its power its projection maps let out, for the
    /// global and the caustic map (light name, global, caustic).
    #[serde(serialize_with = "keyed::coverage")]
    pub light_coverage: Vec<(String, f64, f64)>,
    /// Which optional effects ran, with the reason.
    #[serde(serialize_with = "keyed::effects")]
    pub effects: Vec<(String, String)>,
    /// Camera samples whose radiance had a NaN, infinite or (in an RGB render: single
    /// wavelengths make negative channels) negative channel (dropped from the film).
    pub non_finite_samples: u64,
    /// Photon paths ended because their power turned NaN, infinite or negative (nothing of
    /// them stored from that vertex on), by map name.
    #[serde(serialize_with = "keyed::values")]
    pub non_finite_photons: Vec<(String, u64)>,
    /// Passes whose volume store outgrew `max_volume_photons`: the probability each of
    /// their volume photons was kept with (its power scaled by the inverse), by map name.
    #[serde(serialize_with = "keyed::values")]
    pub volume_keep_probability: Vec<(String, f64)>,
    /// The first invalid value met (the lowest pixel, or the lowest photon index of the
    /// first pass that met one): where, and how to reproduce it.
    pub first_invalid: Option<InvalidValue>,
    /// Photon paths the segment guard (`max_photon_segments`) ended, by map name: 0 unless
    /// a photon is trapped, since Russian roulette ends the rest.
    #[serde(serialize_with = "keyed::values")]
    pub capped_photon_paths: Vec<(String, u64)>,
    /// Camera path branches (the oracle's paths) the depth cap (`max_depth`) ended.
    pub capped_camera_paths: u64,
    /// Work spent going on through glossy lobes ([`GlossyWork`]).
    pub glossy: GlossyWork,
    /// Radiance estimates by name: (estimate, searches run, searches skipped because the
    /// map holds no photon of the estimate's class).
    #[serde(serialize_with = "keyed::searches")]
    pub searches: Vec<(String, u64, u64)>,
}

/// Vertices where paths went on through a glossy lobe by sampling it (glossy-specular
/// lobes, [`crate::materials::bsdf::Material::glossy_specular`], and rough glass for camera
/// paths): part of the stage times of `trace_camera_paths`, `final_gather` and
/// `trace_photon_bounces`.
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct GlossyWork {
    /// Camera-path vertices (each a BSDF sample and its shadow rays).
    pub camera_vertices: u64,
    /// Gather-ray bounces.
    pub gather_bounces: u64,
    /// Photon bounces (both maps).
    pub photon_bounces: u64,
}

/// Where an invalid (NaN, infinite or negative) value appeared, for the report.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct InvalidValue {
    /// "camera sample" or "`<map>` photon".
    pub kind: String,
    /// Pixel (x, y from the top) for a camera sample; (photon index, segment) for a photon.
    pub at: [u64; 2],
    /// The camera sample's index in its pixel; for a photon, 0.
    pub sample: u32,
    /// The path up to the value: its vertices, in order.
    pub path: Vec<String>,
    /// The value itself (radiance or power), RGB.
    pub value: [f32; 3],
}

impl RenderStats {
    /// Adds `run` searches and `skipped` ones to estimate `estimate`'s counters.
    pub fn count_searches(&mut self, estimate: &str, run: u64, skipped: u64) {
        match self.searches.iter_mut().find(|e| e.0 == estimate) {
            Some(e) => {
                e.1 += run;
                e.2 += skipped;
            }
            None => self.searches.push((estimate.to_string(), run, skipped)),
        }
    }

    /// Keeps `v` as [`Self::first_invalid`] unless one is already recorded.
    pub fn note_invalid(&mut self, v: Option<InvalidValue>) {
        if self.first_invalid.is_none() {
            self.first_invalid = v;
        }
    }

    /// Adds the counters of one more progressive pass (`pass`, the `passes`-th: 1 for the
    /// first added): photons emitted, stored and traced and non-finite values are summed
    /// by map, the photon powers' mean and variance averaged over the passes, coverage,
    /// effects and thinning kept once, the first invalid value kept.
    pub fn add_pass(&mut self, pass: RenderStats, passes: u32) {
        fn add(into: &mut Vec<(String, u64)>, from: Vec<(String, u64)>) {
            for (name, n) in from {
                match into.iter_mut().find(|e| e.0 == name) {
                    Some(e) => e.1 += n,
                    None => into.push((name, n)),
                }
            }
        }
        add(&mut self.emitted, pass.emitted);
        add(&mut self.stored, pass.stored);
        add(&mut self.photon_segments, pass.photon_segments);
        add(&mut self.non_finite_photons, pass.non_finite_photons);
        let k = passes.max(1) as f64;
        for (name, mean, var) in pass.photon_power {
            match self.photon_power.iter_mut().find(|e| e.0 == name) {
                Some(e) => {
                    e.1 += (mean - e.1) / k;
                    e.2 += (var - e.2) / k;
                }
                None => self.photon_power.push((name, mean, var)),
            }
        }
        for e in pass.effects {
            if !self.effects.contains(&e) {
                self.effects.push(e);
            }
        }
        if self.light_coverage.is_empty() {
            self.light_coverage = pass.light_coverage;
        }
        for e in pass.volume_keep_probability {
            if !self.volume_keep_probability.iter().any(|x| x.0 == e.0) {
                self.volume_keep_probability.push(e);
            }
        }
        self.non_finite_samples += pass.non_finite_samples;
        add(&mut self.capped_photon_paths, pass.capped_photon_paths);
        self.capped_camera_paths += pass.capped_camera_paths;
        self.glossy.camera_vertices += pass.glossy.camera_vertices;
        self.glossy.gather_bounces += pass.glossy.gather_bounces;
        self.glossy.photon_bounces += pass.glossy.photon_bounces;
        for (name, run, skipped) in pass.searches {
            self.count_searches(&name, run, skipped);
        }
        self.note_invalid(pass.first_invalid);
    }
}

/// What the stages report while they run (both off for `--quiet` without `--report`, and
/// in tests).
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct Progress {
    /// Show progress on stderr: bars on a terminal, else a plain line every
    /// [`LOG_INTERVAL`] (a batch log).
    pub enabled: bool,
}

/// Seconds between a bar's plain lines when stderr is not a terminal.
pub const LOG_INTERVAL: f64 = 10.0;

impl Progress {
    /// A bar over `len` items: on a terminal a bar (with the `cli` feature), else plain lines
    /// every [`LOG_INTERVAL`]; hidden when progress is off.
    pub fn bar(&self, len: u64, what: &str) -> Bar {
        if !self.enabled {
            return Bar::Hidden;
        }
        #[cfg(feature = "cli")]
        if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            use indicatif::{ProgressBar, ProgressStyle};
            let bar = ProgressBar::new(len);
            bar.set_style(
                ProgressStyle::with_template(
                    "{msg:>16} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            bar.set_message(what.to_string());
            return Bar::Terminal(bar);
        }
        Bar::Log(LogBar {
            what: what.to_string(),
            len,
            done: Default::default(),
            start: std::time::Instant::now(),
            printed: std::sync::Mutex::new(0.0),
        })
    }
}

/// A progress bar on stderr, plain lines for a log, or nothing.
pub enum Bar {
    /// Nothing shown.
    Hidden,
    /// A bar on a terminal.
    #[cfg(feature = "cli")]
    Terminal(indicatif::ProgressBar),
    /// A line every [`LOG_INTERVAL`]: `rendering 45% · 31 s · eta 38 s`.
    Log(LogBar),
}

/// The state of [`Bar::Log`].
pub struct LogBar {
    what: String,
    len: u64,
    done: std::sync::atomic::AtomicU64,
    start: std::time::Instant,
    /// Seconds after `start` of the last line printed.
    printed: std::sync::Mutex<f64>,
}

impl Bar {
    /// Advances the bar by `n` items.
    #[inline]
    pub fn inc(&self, n: u64) {
        match self {
            Bar::Hidden => {}
            #[cfg(feature = "cli")]
            Bar::Terminal(b) => b.inc(n),
            Bar::Log(b) => {
                let done = b.done.fetch_add(n, std::sync::atomic::Ordering::Relaxed) + n;
                let t = b.start.elapsed().as_secs_f64();
                // One thread prints; the others go on.
                if let Ok(mut printed) = b.printed.try_lock()
                    && t - *printed >= LOG_INTERVAL
                {
                    *printed = t;
                    let share = done as f64 / b.len.max(1) as f64;
                    let eta = t / share.max(1e-9) - t;
                    eprintln!("{} {:.0}% · {t:.0} s · eta {eta:.0} s", b.what, 100.0 * share);
                }
            }
        }
    }

    /// Removes the bar.
    pub fn finish_and_clear(&self) {
        #[cfg(feature = "cli")]
        if let Bar::Terminal(b) = self {
            b.finish_and_clear();
        }
    }
}

/// The machine's host name, if it has one (`/proc/sys/kernel/hostname`, else `HOSTNAME` or
/// `COMPUTERNAME`).
pub fn host_name() -> Option<String> {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .or_else(|| std::env::var("COMPUTERNAME").ok())
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
}
