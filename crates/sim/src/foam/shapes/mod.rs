//! Built-in foams as [`LabelledSoup`]s, addressed by name like [`crate::shapes`]:
//!
//! - `double:R1,R2` — the standard double bubble of two bubbles of radii `R1` and
//!   `R2` (regions 1 and 2) sharing a spherical wall ([`double_bubble`]). Bare
//!   `double` is `double:1,1` (the equal double bubble, flat wall).
//! - `triple:R` — the symmetric standard triple bubble of three equal bubbles of
//!   sphere radius `R` (regions 1..=3) with three flat walls at 120° around the Z
//!   axis ([`triple_bubble`]). Bare `triple` is `triple:1`.
//! - `cluster:N[,SEED]` — `N` bubbles (2..=64, regions 1..=N) of random radii packed
//!   into a connected cluster with flat power-diagram walls ([`cluster`]). `SEED`
//!   (a u64) defaults to 1; bare `cluster` is `cluster:8,1`.
//! - `lattice:NX,NY,NZ[,SEED]` — `NX·NY·NZ` cells (at most 64, regions 1..=N) on a
//!   cubic lattice of spacing 1 with seeded jitter, so that the power diagram is a
//!   generic foam ([`lattice`]). Bare `lattice` is `lattice:3,3,3,1`.
//!
//! Each is meshed at its default edge length ([`double_edge`], [`triple_edge`],
//! [`CLUSTER_EDGE`], [`LATTICE_EDGE`]). The double and triple bubbles are the exact minimal
//! configurations (Plateau's 120° and 109.47° already hold); the cluster is only a
//! plausible start that the dynamics relax. All are deterministic, welded (shared
//! borders use the same vertices) and pass [`LabelledSoup::validate`].

mod builder;
mod cluster;
mod double;
mod lattice;
mod triple;

#[cfg(test)]
pub(crate) use cluster::foam_of_balls;
pub use cluster::{cluster, ClusterPacking, CLUSTER_EDGE};
pub use double::{double_bubble, double_edge};
pub use lattice::{lattice, lattice_packing, LATTICE_EDGE, LATTICE_MAX_CELLS};
pub use triple::{triple_bubble, triple_edge};

use super::LabelledSoup;

/// Largest `N` accepted by `cluster:N`: beyond, the default mesh outgrows the
/// scenes' budget (≈ 1.2k faces per bubble).
pub const CLUSTER_MAX: u32 = 64;

/// Whether `name` names a built-in foam (`double…`, `triple…`, `cluster…`, `lattice…`, well formed
/// or not), without building it: a cluster takes about a second to mesh, too long
/// for telling a name from a path.
pub fn is_foam_builtin(name: &str) -> bool {
    let kind = name.split_once(':').map_or(name, |(k, _)| k);
    matches!(kind, "double" | "triple" | "cluster" | "lattice")
}

/// Parses a built-in foam name (see the module docs for the list and defaults).
/// Returns `None` if `name` is not a built-in foam; errors are one line starting
/// with the name, in the style of [`crate::shapes::parse_builtin`].
pub fn parse_foam_builtin(name: &str) -> Option<Result<LabelledSoup, String>> {
    let (kind, arg) = match name.split_once(':') {
        Some((k, a)) => (k, Some(a)),
        None => (name, None),
    };
    let parts: Vec<&str> = match arg {
        None => Vec::new(),
        Some(a) => a.split(',').map(str::trim).collect(),
    };
    let positive = |p: &str| p.parse::<f64>().ok().filter(|v| v.is_finite() && *v > 0.0);
    match kind {
        "double" => {
            let radii: Option<Vec<f64>> = parts.iter().map(|p| positive(p)).collect();
            Some(match radii.as_deref() {
                Some(&[]) => Ok(double_bubble(1.0, 1.0, double_edge(1.0, 1.0))),
                Some(&[r1, r2]) if ratio_ok(r1, r2) => {
                    Ok(double_bubble(r1, r2, double_edge(r1, r2)))
                }
                _ => Err(format!(
                    "{name}: expected two radii R1,R2 > 0 within a factor {MAX_RATIO} of each other"
                )),
            })
        }
        "triple" => Some(match parts[..] {
            [] => Ok(triple_bubble(1.0, triple_edge(1.0))),
            [p] => match positive(p) {
                Some(r) => Ok(triple_bubble(r, triple_edge(r))),
                None => Err(format!("{name}: expected one radius R > 0")),
            },
            _ => Err(format!("{name}: expected one radius R > 0")),
        }),
        "cluster" => {
            let usage = || {
                Err(format!(
                    "{name}: expected N[,SEED] with N an integer 2..={CLUSTER_MAX} and SEED an unsigned integer"
                ))
            };
            let n = match parts.first() {
                None => 8,
                Some(p) => match p.parse::<u32>() {
                    Ok(n) if (2..=CLUSTER_MAX).contains(&n) => n,
                    _ => return Some(usage()),
                },
            };
            let seed = match parts.get(1) {
                None => 1,
                Some(p) => match p.parse::<u64>() {
                    Ok(s) => s,
                    Err(_) => return Some(usage()),
                },
            };
            if parts.len() > 2 {
                return Some(usage());
            }
            Some(Ok(cluster(n, seed, CLUSTER_EDGE)))
        }
        "lattice" => Some(parse_lattice(name, &parts)),
        _ => None,
    }
}

/// `lattice:NX,NY,NZ[,SEED]` (bare: `3,3,3,1`).
fn parse_lattice(name: &str, parts: &[&str]) -> Result<LabelledSoup, String> {
    let usage = || {
        format!(
            "{name}: expected NX,NY,NZ[,SEED] with positive integers, NX·NY·NZ in 2..={LATTICE_MAX_CELLS}, and SEED an unsigned integer"
        )
    };
    let (dims, seed) = match parts {
        [] => ([3, 3, 3], 1),
        [x, y, z] | [x, y, z, _] => {
            let dim = |p: &str| p.parse::<u32>().ok().filter(|&d| d >= 1);
            let (Some(x), Some(y), Some(z)) = (dim(x), dim(y), dim(z)) else {
                return Err(usage());
            };
            let seed = match parts.get(3) {
                None => 1,
                Some(p) => p.parse::<u64>().map_err(|_| usage())?,
            };
            ([x, y, z], seed)
        }
        _ => return Err(usage()),
    };
    let cells = dims.iter().try_fold(1u32, |n, &d| n.checked_mul(d));
    if !cells.is_some_and(|n| (2..=LATTICE_MAX_CELLS).contains(&n)) {
        return Err(usage());
    }
    Ok(lattice(dims[0], dims[1], dims[2], seed, LATTICE_EDGE))
}

/// Largest radius ratio `double:` accepts: the default edge is capped by the smaller
/// radius, so the face count grows with the ratio squared (≈ 46k faces at 10).
pub const MAX_RATIO: f64 = 10.0;

fn ratio_ok(r1: f64, r2: f64) -> bool {
    r1.max(r2) <= MAX_RATIO * r1.min(r2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_with_defaults_and_one_line_errors() {
        assert!(parse_foam_builtin("icosphere:3").is_none());
        assert!(parse_foam_builtin("doubles").is_none());
        let d = parse_foam_builtin("double").unwrap().unwrap();
        assert_eq!(d, double_bubble(1.0, 1.0, double_edge(1.0, 1.0)));
        let d = parse_foam_builtin("double:1,2").unwrap().unwrap();
        assert_eq!(d.regions, 3);
        d.validate().unwrap();
        let t = parse_foam_builtin("triple:0.5").unwrap().unwrap();
        assert_eq!(t, triple_bubble(0.5, triple_edge(0.5)));
        let c = parse_foam_builtin("cluster:3").unwrap().unwrap();
        assert_eq!(c, cluster(3, 1, CLUSTER_EDGE));
        let l = parse_foam_builtin("lattice:2,1,1,4").unwrap().unwrap();
        assert_eq!(l, lattice(2, 1, 1, 4, LATTICE_EDGE));
        assert_eq!(
            parse_foam_builtin("double:1").unwrap().unwrap_err(),
            format!(
                "double:1: expected two radii R1,R2 > 0 within a factor {MAX_RATIO} of each other"
            )
        );
        for bad in [
            "double:1",
            "double:1,2,3",
            "double:1,-2",
            "double:1,x",
            "double:1,inf",
            "double:1,11",
            "triple:0",
            "triple:1,2",
            "triple:",
            "cluster:1",
            "cluster:x",
            "cluster:65",
            "cluster:4,-1",
            "cluster:4,1,2",
            "lattice:3,3",
            "lattice:1,1,1",
            "lattice:5,5,5",
            "lattice:0,2,2",
            "lattice:2,2,x",
            "lattice:2,2,2,-1",
            "lattice:2,2,2,1,1",
        ] {
            let e = parse_foam_builtin(bad).unwrap().unwrap_err();
            assert!(e.starts_with(&format!("{bad}: expected")), "{e}");
            assert!(!e.contains('\n'));
        }
    }

    #[test]
    fn the_cheap_name_test_agrees_with_the_parser() {
        for name in [
            "double",
            "double:1,2",
            "double:x",
            "triple:1",
            "triple",
            "cluster:3,2",
            "cluster:0",
            "lattice:2,1,1",
            "lattice:x",
            "icosphere:3",
            "doubles:1",
            "cube",
            "foam.obj",
        ] {
            assert_eq!(
                is_foam_builtin(name),
                parse_foam_builtin(name).is_some(),
                "{name}"
            );
        }
    }
}
