//! Fuzzing the glTF loader (and, for files that load, the whole render): byte-wise and
//! structural mutations of a minimal scene and of the shared scenes must never panic.
//! Bounded by `PHOTONMAP_FUZZ_SECONDS` (default 20 s in CI); prints the executions.

mod common;
#[path = "common/gltf.rs"]
mod gltf_writer;

use std::sync::Mutex;
use std::time::{Duration, Instant};

use bevy_ecs::prelude::*;
use photonmap::pipeline::settings::RenderSettings;
use photonmap::util::rng::{Domain, Rng};
use serde_json::{Value, json};

static LAST_PANIC: Mutex<Option<String>> = Mutex::new(None);

fn mutate_bytes(b: &mut Vec<u8>, r: &mut Rng) {
    let n = b.len().max(1);
    let at = (r.next_u32() as usize) % n;
    match r.next_u32() % 5 {
        0 => {
            if let Some(x) = b.get_mut(at) {
                *x ^= 1 << (r.next_u32() % 8);
            }
        }
        1 => {
            if let Some(x) = b.get_mut(at) {
                *x = b"0123456789-.e,:{}[]\"\\"[(r.next_u32() % 21) as usize];
            }
        }
        2 => b.truncate(at),
        3 => {
            let len = ((r.next_u32() % 64) as usize).min(b.len() - at.min(b.len()));
            let piece = b[at..at + len].to_vec();
            b.splice(at..at, piece);
        }
        _ => {
            let end = (at + (r.next_u32() % 32) as usize).min(b.len());
            b.drain(at..end);
        }
    }
}

fn mutate_json(v: &mut Value, r: &mut Rng, depth: u32) {
    let pick = r.next_u32();
    match v {
        Value::Object(m) if !m.is_empty() && depth < 8 => {
            let keys: Vec<String> = m.keys().cloned().collect();
            let k = &keys[(pick as usize) % keys.len()];
            if pick.is_multiple_of(7) {
                m.remove(k);
            } else {
                mutate_json(m.get_mut(k).unwrap(), r, depth + 1);
            }
        }
        Value::Array(a) if !a.is_empty() && depth < 8 => {
            let i = (pick as usize) % a.len();
            match pick % 9 {
                0 => a.clear(),
                1 => {
                    let x = a[i].clone();
                    a.push(x)
                }
                _ => mutate_json(&mut a[i], r, depth + 1),
            }
        }
        _ => {
            *v = match pick % 10 {
                0 => json!(-1),
                1 => json!(0),
                2 => json!(1e39),
                3 => json!(4294967295u64),
                4 => json!("NaN"),
                5 => json!(null),
                6 => json!([]),
                7 => json!({}),
                8 => json!(-0.5),
                _ => json!(1234567),
            }
        }
    }
}

#[test]
fn mutated_scenes_never_panic() {
    let seconds: u64 = std::env::var("PHOTONMAP_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let mut seeds: Vec<Vec<u8>> = vec![serde_json::to_vec(&gltf_writer::scene(None)).unwrap()];
    if let Some(refs) = common::shared_refs() {
        for s in ["cornell-diffuse", "cornell-spheres", "cornell-fog"] {
            seeds.push(std::fs::read(refs.join(format!("scenes/{s}.gltf"))).unwrap());
        }
    }
    let dir = std::env::temp_dir().join(format!("photonmap-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("case.gltf");
    std::panic::set_hook(Box::new(|info| {
        *LAST_PANIC.lock().unwrap() = Some(info.to_string());
    }));
    let settings = RenderSettings {
        global_photons: 100,
        caustic_photons: 100,
        spp: 1,
        gather_rays: 1,
        ..Default::default()
    };
    let mut rng = Rng::new(2026, Domain::Pixel, 0);
    let (start, mut runs, mut loaded) = (Instant::now(), 0u64, 0u64);
    while start.elapsed() < Duration::from_secs(seconds) {
        // The minimal scene most of the time: it is 1000x faster to parse.
        let base = if rng.next_u32().is_multiple_of(16) {
            &seeds[(rng.next_u32() as usize) % seeds.len()]
        } else {
            &seeds[0]
        };
        let bytes = if rng.next_u32().is_multiple_of(2) {
            let mut b = base.clone();
            for _ in 0..1 + rng.next_u32() % 4 {
                mutate_bytes(&mut b, &mut rng);
            }
            b
        } else {
            let mut v: Value = serde_json::from_slice(base).unwrap();
            for _ in 0..1 + rng.next_u32() % 3 {
                mutate_json(&mut v, &mut rng, 0);
            }
            serde_json::to_vec(&v).unwrap()
        };
        std::fs::write(&path, &bytes).unwrap();
        let s = settings.clone();
        let result = std::panic::catch_unwind(|| {
            let mut world = World::new();
            if photonmap::scene::loader::load_gltf(&path, &mut world).is_ok() {
                photonmap::pipeline::driver::set_camera_size(&mut world, 2, 2);
                let mut schedule = photonmap::pipeline::schedule::render_schedule(&s);
                photonmap::pipeline::driver::prepare_world(
                    &mut world,
                    s,
                    Default::default(),
                    Default::default(),
                );
                photonmap::pipeline::driver::run(&mut world, &mut schedule, Some(1)).ok();
                let film = world.get_resource::<photonmap::render::film::Film>();
                assert!(
                    film.is_none_or(|f| f.non_finite_pixels() == 0),
                    "NaN or Inf in the image"
                );
                return true;
            }
            false
        });
        runs += 1;
        match result {
            Ok(true) => loaded += 1,
            Ok(false) => {}
            Err(_) => {
                let kept = dir.join(format!("panic-{runs}.gltf"));
                std::fs::write(&kept, &bytes).ok();
                let _ = std::panic::take_hook();
                panic!(
                    "case {runs} panicked ({}); input kept at {}",
                    LAST_PANIC.lock().unwrap().clone().unwrap_or_default(),
                    kept.display()
                );
            }
        }
    }
    let _ = std::panic::take_hook();
    eprintln!("fuzz: {runs} executions in {seconds} s, {loaded} loaded and rendered, no panic");
    std::fs::remove_dir_all(&dir).ok();
    // "Never panics" says something only if both paths ran: mutants the loader refuses, and
    // mutants it accepts, which go on through the whole render (about 6% of them with
    // these mutations, so hundreds in 20 s; one in a 1 s run is all but certain).
    assert!(
        loaded > 0,
        "no mutant loaded: the fuzzer never reached the renderer ({runs} executions)"
    );
    assert!(
        loaded < runs,
        "every mutant loaded: the loader's refusals were never exercised"
    );
}
