//! The one conversion from a scene file to a simulation run: its `[simulation]`,
//! `[film]`, `[bursting]`, `[[burst]]` and wire-velocity settings become a
//! [`RunConfig`], its meshes a [`bubble_sim::run::RunInput`] (crate::world). Used by
//! `simulate`, `render` and the window alike; errors name the scene.

use crate::scene::Scene;
use anyhow::{anyhow, bail, Result};
use bubble_sim::dynamics::SimParams;
use bubble_sim::run::{
    BurstTrigger, BurstingConfig, RemeshConfig, RunConfig, RunInput, ScheduledBurst,
    ScheduledWallBurst, SimRun,
};
use glam::DVec3;

/// The run's parameters from the scene (after any command-line overrides).
pub fn run_config(scene: &Scene) -> Result<RunConfig> {
    let f = &scene.file;
    let s = &f.simulation;
    let params = s.validated_params(&scene.name)?;
    let mut bursts = Vec::with_capacity(f.bursts.len());
    let mut wall_bursts = Vec::new();
    for (i, b) in f.bursts.iter().enumerate() {
        let at = match (b.step, b.time) {
            (Some(s), _) => BurstTrigger::Step(s),
            (None, Some(t)) => BurstTrigger::Time(t),
            (None, None) => bail!("{}: [[burst]] {i}: no time or step", scene.name),
        };
        match (b.bubble, b.wall) {
            (Some(bubble), None) => bursts.push(ScheduledBurst { bubble, at }),
            (None, Some(wall)) => wall_bursts.push(ScheduledWallBurst { wall, at }),
            _ => bail!(
                "{}: [[burst]] {i}: give exactly one of bubble or wall",
                scene.name
            ),
        }
    }
    Ok(RunConfig {
        params,
        remesh: RemeshConfig {
            every: s.remesh_every,
            iterations: s.remesh_iterations,
            target_edge: s.target_edge,
            border_refinement: s.border_refinement,
            t1_threshold: s.t1_threshold,
        },
        film: f.film.clone(),
        bursting: f
            .bursting
            .as_ref()
            .map_or(BurstingConfig::default(), |b| BurstingConfig {
                threshold_nm: b.threshold_nm,
                hole_duration: b.hole_duration,
            }),
        bursts,
        wall_bursts,
        wire_velocity: f
            .wire_films
            .iter()
            .map(|w| w.wire_velocity.iter().map(|&v| DVec3::from(v)).collect())
            .collect(),
        // The drawn radius of the borders is where their liquid starts.
        border_radius: f.render.plateau_border_radius,
        merge: f.contact.as_ref().and_then(|c| c.merge_params()),
        pinch_loop_edges: s.pinch_loop_edges,
        blow: f
            .wire_films
            .iter()
            .map(|w| w.blow.map(|b| b.config()))
            .collect(),
    })
}

/// A run of the scene's meshes with `config` (from [`run_config`], perhaps edited, as
/// the window does with its panel's parameters).
pub fn start_run(scene: &Scene, input: RunInput, config: RunConfig) -> Result<SimRun> {
    SimRun::new(input, config).map_err(|e| anyhow!("{}: {e}", scene.name))
}

/// The scene's run, its parameters checked before any mesh is loaded.
pub fn build_run(scene: &Scene) -> Result<SimRun> {
    let config = run_config(scene)?;
    let input = crate::world::load_bubbles(scene)?;
    start_run(scene, input, config)
}

/// Like [`build_run`] with the meshes already loaded and other dynamics parameters
/// (the window edits both); the rest comes from the scene.
pub fn build_run_with(scene: &Scene, input: RunInput, params: SimParams) -> Result<SimRun> {
    let config = RunConfig {
        params,
        ..run_config(scene)?
    };
    start_run(scene, input, config)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::parse_scene_text;
    use std::path::PathBuf;

    fn scene(text: &str) -> Scene {
        Scene {
            file: parse_scene_text(text, "test.toml").unwrap(),
            base_dir: PathBuf::from("."),
            name: "test.toml".into(),
        }
    }

    const TWO: &str = "[simulation]\ndt = 0.002\nremesh_every = 0\n\n\
        [[bubble]]\nmesh = \"icosphere:2\"\ntranslate = [-1.5, 0, 0]\nthickness_nm = 400\nior = 1.30\n\n\
        [[bubble]]\nmesh = \"icosphere:3\"\nscale = 0.8\ntranslate = [1.5, 0, 0]\nthickness_nm = 600\nior = 1.40\n\n\
        [[bubble]]\nmesh = \"icosphere:1\"\nscale = 0.5\ntranslate = [0, 2, 0]\nthickness_nm = 700\nior = 1.50\n";

    #[test]
    fn scheduled_bubble_must_exist() {
        let text = format!("{TWO}\n[[burst]]\nbubble = 3\ntime = 0.1\n");
        let msg = format!("{:#}", build_run(&scene(&text)).err().unwrap());
        assert_eq!(
            msg,
            "test.toml: [[burst]] 0: bubble 3 does not exist (the scene has 3 bubbles, numbered from 0)"
        );
    }

    /// `[[burst]] wall = [a, b]` goes to the run's wall schedule; a wall the foam does
    /// not have, or a wall in a scene without a foam, is one line naming it.
    #[test]
    fn scheduled_walls_must_exist() {
        let foam = "[simulation]\nremesh_every = 0\n[[bubble]]\nmesh = \"double:1,1\"\n";
        let c = run_config(&scene(&format!(
            "{foam}[[burst]]\nwall = [2, 1]\nstep = 4\n"
        )))
        .unwrap();
        assert_eq!(
            c.wall_bursts,
            [ScheduledWallBurst {
                wall: [2, 1],
                at: BurstTrigger::Step(4)
            }]
        );
        assert!(c.bursts.is_empty());
        for (text, want) in [
            (
                format!("{foam}[[burst]]\nwall = [1, 5]\nstep = 4\n"),
                "test.toml: [[burst]] wall = [1, 5]: region 5 does not exist (the foam has regions 0..3, 0 the air)",
            ),
            (
                format!("{foam}[[burst]]\nbubble = 2\nstep = 4\n"),
                "test.toml: [[burst]] bubble = 2: bubble 2 does not exist (the foam's bubbles are regions 1..3, bubble k region k + 1)",
            ),
            (
                format!("{TWO}[[burst]]\nwall = [1, 2]\nstep = 4\n"),
                "test.toml: [[burst]] wall = [1, 2]: walls burst only in foams (the scene has no [[cluster]] or labelled mesh)",
            ),
        ] {
            let msg = format!("{:#}", build_run(&scene(&text)).err().unwrap());
            assert_eq!(msg, want);
        }
    }

    /// Every table a run reads arrives in its configuration.
    #[test]
    fn the_scene_becomes_the_run_config() {
        let text = format!(
            "{TWO}\n[film]\nevaporation_rate = 5\n[bursting]\nthreshold_nm = 30\nhole_duration = 0.2\n\
             [[burst]]\nbubble = 2\nstep = 3\n[[burst]]\nbubble = 0\ntime = 0.5\n\
             [[wire_film]]\nmesh = \"wand:1\"\nwire_velocity = [[0, 1, 0]]\n"
        );
        let c = run_config(&scene(&text)).unwrap();
        assert_eq!(c.params.dt, bubble_sim::dynamics::Dt::Fixed(0.002));
        assert_eq!(c.params.damping, 1.0);
        assert_eq!(
            c.remesh,
            RemeshConfig {
                every: 0,
                iterations: 5,
                target_edge: None,
                ..RemeshConfig::default()
            }
        );
        assert_eq!(c.film.unwrap().evaporation_rate, 5.0);
        assert_eq!(
            c.bursting,
            BurstingConfig {
                threshold_nm: Some(30.0),
                hole_duration: 0.2
            }
        );
        assert_eq!(
            c.bursts,
            [
                ScheduledBurst {
                    bubble: 2,
                    at: BurstTrigger::Step(3)
                },
                ScheduledBurst {
                    bubble: 0,
                    at: BurstTrigger::Time(0.5)
                }
            ]
        );
        assert_eq!(c.wire_velocity, [vec![DVec3::Y]]);
        let bad = scene("[simulation]\ntarget_edge = -1\n[[bubble]]\nmesh = \"icosphere:1\"\n");
        let msg = format!("{:#}", build_run(&bad).err().unwrap());
        assert_eq!(msg, "test.toml: target_edge must be positive, got -1");
        let bad =
            scene("[simulation]\nborder_refinement = 1.5\n[[bubble]]\nmesh = \"icosphere:1\"\n");
        let msg = format!("{:#}", build_run(&bad).err().unwrap());
        assert!(
            msg.contains("border_refinement must be in (0, 1], not 1.5"),
            "{msg}"
        );
    }

    /// `[[bubble]] velocity` and `[contact]` reach the run: the bubbles start moving
    /// and, merging, are simulated as one foam (bubble k is region k + 1).
    #[test]
    fn velocities_and_contact_reach_the_run() {
        let text = "[simulation]\nremesh_every = 0\n[contact]\nmerge_distance = 0.25\n\
            [[bubble]]\nmesh = \"icosphere:1\"\nvelocity = [0.5, 0, 0]\n\
            [[bubble]]\nmesh = \"icosphere:1\"\ntranslate = [3, 0, 0]\n";
        let s = scene(text);
        let c = run_config(&s).unwrap();
        assert_eq!(c.merge.unwrap().distance, 0.25);
        let input = crate::world::load_bubbles(&s).unwrap();
        assert_eq!(input.velocities.len(), input.soup.positions.len());
        assert_eq!(input.velocities[0], DVec3::new(0.5, 0.0, 0.0));
        assert_eq!(*input.velocities.last().unwrap(), DVec3::ZERO);
        let run = build_run(&s).unwrap();
        assert_eq!(run.face_labels().unwrap().regions, 3);
        let v = run.simulation().unwrap().velocities();
        assert_eq!(v[0], DVec3::new(0.5, 0.0, 0.0));
        // Without [contact] they stay two plain bubbles; `merge = false` likewise.
        let plain = text.replace("[contact]\nmerge_distance = 0.25\n", "");
        assert!(run_config(&scene(&plain)).unwrap().merge.is_none());
        assert!(build_run(&scene(&plain)).unwrap().face_labels().is_none());
        let off = text.replace("merge_distance = 0.25", "merge = false");
        assert!(run_config(&scene(&off)).unwrap().merge.is_none());
        // Bad values are one-line errors naming the entry.
        let bad = |t: &str| format!("{:#}", parse_scene_text(t, "test.toml").unwrap_err());
        let msg = bad(&text.replace("0.25", "1.5"));
        assert_eq!(
            msg,
            "test.toml: [contact]: merge distance must be in (0, 1] (a fraction of the target edge), not 1.5"
        );
        let msg = bad("[[wire_film]]\nmesh = \"wand:1\"\nvelocity = [1, 0, 0]\n");
        assert!(
            msg.contains("wire_film 0: velocity belongs to [[bubble]]"),
            "{msg}"
        );
        let msg = bad("[[bubble]]\nmesh = \"icosphere:1\"\nvelocity = [1, nan, 0]\n");
        assert_eq!(msg, "test.toml: bubble 0: velocity must be finite");
        let msg = bad("[contact]\nmerge_dist = 0.2\n");
        assert!(msg.contains("unknown field `merge_dist`"), "{msg}");
    }
}
