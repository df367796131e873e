//! Turning an arbitrary triangle soup into a valid halfedge mesh: weld, drop
//! degenerate and duplicate triangles, reject non-manifold input, orient
//! consistently and outward, split into components (one bubble each).
//!
//! Edge grouping uses a per-vertex bucket array rather than a hash map, so building
//! is linear in practice and cheap enough to run before every remeshing.

use super::{EdgeId, FaceId, HalfedgeId, HalfedgeMesh, MeshError, VertexId, INVALID};
use crate::soup::TriangleSoup;
use glam::DVec3;
use std::collections::HashMap;
use std::ops::Range;

/// What the builder repairs and what it rejects.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildOptions {
    /// Merge vertices closer than `weld_tolerance × bounding-box diagonal`
    /// (glTF splits vertices at UV/normal seams).
    pub weld: bool,
    pub weld_tolerance: f64,
    /// Drop triangles whose area is below `degenerate_tolerance × longest edge²`
    /// (triangles with a repeated vertex are always dropped).
    pub remove_degenerate: bool,
    pub degenerate_tolerance: f64,
    /// Drop triangles over the same three vertices as an earlier one.
    pub remove_duplicates: bool,
    /// Flip closed components with negative signed volume so normals point out.
    pub orient_outward: bool,
    /// Fail unless every component is closed (a bubble must be watertight).
    pub require_closed: bool,
}

impl Default for BuildOptions {
    fn default() -> Self {
        Self {
            weld: true,
            weld_tolerance: 1e-6,
            remove_degenerate: true,
            degenerate_tolerance: 1e-12,
            remove_duplicates: true,
            orient_outward: true,
            require_closed: false,
        }
    }
}

impl BuildOptions {
    /// Defaults plus `require_closed`: what a bubble needs.
    pub fn closed() -> Self {
        Self {
            require_closed: true,
            ..Self::default()
        }
    }
}

/// One connected component of the built mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct ComponentInfo {
    pub closed: bool,
    pub boundary_edges: usize,
    /// Vertex ids of this component in the built mesh (contiguous).
    pub vertices: Range<u32>,
    /// Face ids of this component in the built mesh (contiguous).
    pub faces: Range<u32>,
    /// Enclosed volume after orientation (positive for closed components when
    /// `orient_outward`); meaningless for open ones.
    pub signed_volume: f64,
    /// Whether the whole component was turned inside out to face outward.
    pub flipped: bool,
}

/// What the builder did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BuildReport {
    pub input_vertices: usize,
    pub input_triangles: usize,
    /// Input vertices merged into an earlier one.
    pub welded_vertices: usize,
    /// Input vertices no kept triangle uses.
    pub unused_vertices: usize,
    pub degenerate_removed: usize,
    pub duplicates_removed: usize,
    /// Triangles whose winding was reversed to agree with their neighbours.
    pub faces_reoriented: usize,
    pub components: Vec<ComponentInfo>,
}

/// A built mesh with its report and the input → mesh vertex map (`INVALID` for
/// dropped vertices), which [`super::VertexAttributes::weld`] uses to carry data.
#[derive(Clone, Debug)]
pub struct BuiltMesh {
    pub mesh: HalfedgeMesh,
    pub report: BuildReport,
    pub vertex_map: Vec<u32>,
}

impl HalfedgeMesh {
    /// Builds from a soup, repairing what [`BuildOptions`] allows.
    pub fn from_soup(soup: &TriangleSoup, opts: &BuildOptions) -> Result<BuiltMesh, MeshError> {
        build_from_soup(soup, opts)
    }
}

/// Edge adjacency of a triangle list: `corner_edge[3t + k]` is the edge of
/// corner `k` (from `tri[k]` to `tri[k+1]`); `edge_corners[e]` the (up to two)
/// corners `3t + k` using it.
struct EdgeGroups {
    corner_edge: Vec<u32>,
    edge_corners: Vec<[u32; 2]>,
}

fn group_edges(n_vertices: usize, tris: &[[u32; 3]]) -> Result<EdgeGroups, MeshError> {
    // Bucket corners by their lower vertex (CSR), then group by the upper vertex.
    let mut start = vec![0u32; n_vertices + 1];
    for t in tris {
        for k in 0..3 {
            start[t[k].min(t[(k + 1) % 3]) as usize + 1] += 1;
        }
    }
    for i in 0..n_vertices {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut entries = vec![(0u32, 0u32); tris.len() * 3];
    for (ti, t) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let lo = a.min(b) as usize;
            entries[fill[lo] as usize] = (a.max(b), (3 * ti + k) as u32);
            fill[lo] += 1;
        }
    }
    let mut corner_edge = vec![INVALID; tris.len() * 3];
    let mut edge_corners: Vec<[u32; 2]> = Vec::with_capacity(tris.len() * 3 / 2 + 1);
    for lo in 0..n_vertices {
        let bucket = &mut entries[start[lo] as usize..start[lo + 1] as usize];
        bucket.sort_unstable();
        let mut i = 0;
        while i < bucket.len() {
            let mut j = i + 1;
            while j < bucket.len() && bucket[j].0 == bucket[i].0 {
                j += 1;
            }
            if j - i > 2 {
                return Err(MeshError::NonManifoldEdge {
                    a: lo as u32,
                    b: bucket[i].0,
                    faces: j - i,
                });
            }
            let e = edge_corners.len() as u32;
            let second = if j - i == 2 { bucket[i + 1].1 } else { INVALID };
            edge_corners.push([bucket[i].1, second]);
            for entry in &bucket[i..j] {
                corner_edge[entry.1 as usize] = e;
            }
            i = j;
        }
    }
    Ok(EdgeGroups {
        corner_edge,
        edge_corners,
    })
}

/// Welds positions: representative (lowest input index) of every vertex.
fn weld(positions: &[DVec3], used: &[bool], tol: f64) -> Vec<u32> {
    let mut rep: Vec<u32> = (0..positions.len() as u32).collect();
    if tol <= 0.0 || !tol.is_finite() {
        let mut exact: HashMap<[u64; 3], u32> = HashMap::new();
        for (i, p) in positions.iter().enumerate() {
            if used[i] {
                // +0.0 normalises -0.0 so they weld.
                let key = [
                    (p.x + 0.0).to_bits(),
                    (p.y + 0.0).to_bits(),
                    (p.z + 0.0).to_bits(),
                ];
                rep[i] = *exact.entry(key).or_insert(i as u32);
            }
        }
        return rep;
    }
    let inv = 1.0 / tol;
    let cell = |p: DVec3| -> [i64; 3] {
        [
            (p.x * inv).floor() as i64,
            (p.y * inv).floor() as i64,
            (p.z * inv).floor() as i64,
        ]
    };
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    let tol2 = tol * tol;
    for (i, &p) in positions.iter().enumerate() {
        if !used[i] {
            continue;
        }
        let c = cell(p);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        for &r in list {
                            if positions[r as usize].distance_squared(p) <= tol2 {
                                found = Some(r);
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        match found {
            Some(r) => rep[i] = r,
            None => grid.entry(c).or_default().push(i as u32),
        }
    }
    rep
}

fn build_from_soup(soup: &TriangleSoup, opts: &BuildOptions) -> Result<BuiltMesh, MeshError> {
    let nv_in = soup.positions.len();
    let mut report = BuildReport {
        input_vertices: nv_in,
        input_triangles: soup.triangles.len(),
        ..Default::default()
    };
    let mut used = vec![false; nv_in];
    for (ti, t) in soup.triangles.iter().enumerate() {
        for &i in t {
            if i as usize >= nv_in {
                return Err(MeshError::IndexOutOfRange {
                    triangle: ti,
                    index: i,
                    len: nv_in,
                });
            }
            used[i as usize] = true;
        }
    }
    for (i, p) in soup.positions.iter().enumerate() {
        if used[i] && !p.is_finite() {
            return Err(MeshError::NonFinitePosition { vertex: i });
        }
    }
    let rep = if opts.weld {
        let (lo, hi) = soup.bounds().unwrap_or((DVec3::ZERO, DVec3::ZERO));
        weld(
            &soup.positions,
            &used,
            opts.weld_tolerance * lo.distance(hi),
        )
    } else {
        (0..nv_in as u32).collect()
    };
    report.welded_vertices = (0..nv_in)
        .filter(|&i| used[i] && rep[i] != i as u32)
        .count();

    // Triangles over representatives, cleaned. `orig[t]` = input triangle index.
    let mut tris: Vec<[u32; 3]> = Vec::with_capacity(soup.triangles.len());
    let mut orig: Vec<u32> = Vec::with_capacity(soup.triangles.len());
    for (ti, t) in soup.triangles.iter().enumerate() {
        let t = t.map(|i| rep[i as usize]);
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            report.degenerate_removed += 1;
            continue;
        }
        if opts.remove_degenerate {
            let [a, b, c] = t.map(|i| soup.positions[i as usize]);
            let longest = (b - a)
                .length_squared()
                .max((c - b).length_squared())
                .max((a - c).length_squared());
            if 0.5 * (b - a).cross(c - a).length() <= opts.degenerate_tolerance * longest {
                report.degenerate_removed += 1;
                continue;
            }
        }
        tris.push(t);
        orig.push(ti as u32);
    }
    if opts.remove_duplicates {
        let mut keys: Vec<([u32; 3], u32)> = tris
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let mut k = *t;
                k.sort_unstable();
                (k, i as u32)
            })
            .collect();
        keys.sort_unstable();
        let mut keep = vec![true; tris.len()];
        for w in keys.windows(2) {
            if w[0].0 == w[1].0 {
                keep[w[1].1 as usize] = false;
            }
        }
        report.duplicates_removed = keep.iter().filter(|k| !**k).count();
        let mut i = 0;
        tris.retain(|_| {
            i += 1;
            keep[i - 1]
        });
        let mut i = 0;
        orig.retain(|_| {
            i += 1;
            keep[i - 1]
        });
    }
    if tris.is_empty() {
        return Err(MeshError::Empty);
    }
    let groups = group_edges(nv_in, &tris)?;

    // BFS over faces: components and consistent winding. flip[t]: reverse t.
    let nt = tris.len();
    let mut comp = vec![INVALID; nt];
    let mut flip = vec![false; nt];
    let mut order: Vec<u32> = Vec::with_capacity(nt); // faces grouped by component
    let mut comp_ranges: Vec<Range<usize>> = Vec::new();
    let mut queue = std::collections::VecDeque::new();
    for seed in 0..nt {
        if comp[seed] != INVALID {
            continue;
        }
        let c = comp_ranges.len() as u32;
        let begin = order.len();
        comp[seed] = c;
        queue.push_back(seed as u32);
        while let Some(t) = queue.pop_front() {
            order.push(t);
            let t = t as usize;
            for k in 0..3 {
                let e = groups.corner_edge[3 * t + k] as usize;
                let [c0, c1] = groups.edge_corners[e];
                if c1 == INVALID {
                    continue;
                }
                let other = if c0 as usize == 3 * t + k { c1 } else { c0 };
                let (u, ok) = ((other / 3) as usize, (other % 3) as usize);
                // Same direction of traversal => one of the two must be reversed.
                let same = tris[t][k] == tris[u][ok];
                let want = flip[t] ^ same;
                if comp[u] == INVALID {
                    comp[u] = c;
                    flip[u] = want;
                    queue.push_back(u as u32);
                } else if flip[u] != want {
                    return Err(MeshError::NonOrientable {
                        triangle: orig[u] as usize,
                    });
                }
            }
        }
        let range = begin..order.len();
        // Open components: keep the majority's winding (fewest triangles touched).
        let flipped = order[range.clone()]
            .iter()
            .filter(|&&t| flip[t as usize])
            .count();
        if 2 * flipped > range.len() {
            for &t in &order[range.clone()] {
                flip[t as usize] = !flip[t as usize];
            }
        }
        comp_ranges.push(range);
    }

    // Closedness and outward orientation per component.
    let oriented = |t: usize, flip: &[bool]| -> [u32; 3] {
        let [a, b, c] = tris[t];
        if flip[t] {
            [a, c, b]
        } else {
            [a, b, c]
        }
    };
    let mut comp_info: Vec<(bool, usize, f64, bool)> = Vec::new();
    for r in &comp_ranges {
        let mut boundary = 0;
        let mut vol = 0.0;
        for &t in &order[r.clone()] {
            let t = t as usize;
            for k in 0..3 {
                if groups.edge_corners[groups.corner_edge[3 * t + k] as usize][1] == INVALID {
                    boundary += 1;
                }
            }
            let [a, b, c] = oriented(t, &flip).map(|i| soup.positions[i as usize]);
            vol += a.dot(b.cross(c)) / 6.0;
        }
        let closed = boundary == 0;
        let mut flipped = false;
        if closed && opts.orient_outward && vol < 0.0 {
            for &t in &order[r.clone()] {
                flip[t as usize] = !flip[t as usize];
            }
            vol = -vol;
            flipped = true;
        }
        comp_info.push((closed, boundary, vol, flipped));
    }
    report.faces_reoriented = (0..nt)
        .filter(|&t| {
            let c = comp[t] as usize;
            flip[t] != comp_info[c].3
        })
        .count();

    // Vertex numbering: by component, first use order.
    let mut new_id = vec![INVALID; nv_in];
    let mut new_to_old: Vec<u32> = Vec::new();
    let mut vertex_component: Vec<u32> = Vec::new();
    let mut vranges = Vec::new();
    for (c, r) in comp_ranges.iter().enumerate() {
        let begin = new_to_old.len() as u32;
        for &t in &order[r.clone()] {
            for &v in &tris[t as usize] {
                if new_id[v as usize] == INVALID {
                    new_id[v as usize] = new_to_old.len() as u32;
                    new_to_old.push(v);
                    vertex_component.push(c as u32);
                }
            }
        }
        vranges.push(begin..new_to_old.len() as u32);
    }

    // Oriented faces in component order, with the edge of each oriented side.
    let faces: Vec<([u32; 3], [u32; 3])> = order
        .iter()
        .map(|&t| {
            let t = t as usize;
            let ce = |k: usize| groups.corner_edge[3 * t + k];
            let verts = oriented(t, &flip).map(|v| new_id[v as usize]);
            let edges = if flip[t] {
                [ce(2), ce(1), ce(0)]
            } else {
                [ce(0), ce(1), ce(2)]
            };
            (verts, edges)
        })
        .collect();
    let positions: Vec<DVec3> = new_to_old
        .iter()
        .map(|&o| soup.positions[o as usize])
        .collect();
    let n_components = comp_ranges.len() as u32;
    let mesh = assemble(
        positions,
        vertex_component,
        n_components,
        &faces,
        groups.edge_corners.len(),
        &new_to_old,
    )?;

    for (c, r) in comp_ranges.iter().enumerate() {
        let (closed, boundary_edges, signed_volume, flipped) = comp_info[c];
        report.components.push(ComponentInfo {
            closed,
            boundary_edges,
            vertices: vranges[c].clone(),
            faces: r.start as u32..r.end as u32,
            signed_volume,
            flipped,
        });
    }
    if opts.require_closed {
        if let Some((c, info)) = report
            .components
            .iter()
            .enumerate()
            .find(|(_, i)| !i.closed)
        {
            return Err(MeshError::NotClosed {
                component: c,
                boundary_edges: info.boundary_edges,
            });
        }
    }
    let vertex_map: Vec<u32> = (0..nv_in)
        .map(|i| {
            if used[i] {
                new_id[rep[i] as usize]
            } else {
                INVALID
            }
        })
        .collect();
    report.unused_vertices = vertex_map.iter().filter(|&&m| m == INVALID).count();
    Ok(BuiltMesh {
        mesh,
        report,
        vertex_map,
    })
}

/// Trusted path for compact simulation arrays (see `HalfedgeMesh::from_compact`).
pub(super) fn from_indexed(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    component: Option<&[u32]>,
) -> Result<HalfedgeMesh, MeshError> {
    let nv = positions.len();
    for (ti, t) in triangles.iter().enumerate() {
        for &i in t {
            if i as usize >= nv {
                return Err(MeshError::IndexOutOfRange {
                    triangle: ti,
                    index: i,
                    len: nv,
                });
            }
        }
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            return Err(MeshError::Invalid(format!(
                "triangle {ti} has a repeated vertex"
            )));
        }
    }
    let groups = group_edges(nv, triangles)?;
    let faces: Vec<([u32; 3], [u32; 3])> = triangles
        .iter()
        .enumerate()
        .map(|(t, &v)| {
            let ce = |k: usize| groups.corner_edge[3 * t + k];
            (v, [ce(0), ce(1), ce(2)])
        })
        .collect();
    let comp: Vec<u32> = match component {
        Some(c) if c.len() == nv => c.to_vec(),
        Some(c) => {
            return Err(MeshError::AttributeLength {
                name: "component".into(),
                len: c.len(),
                expected: nv,
            })
        }
        None => vec![0; nv],
    };
    let n_components = comp.iter().copied().max().map_or(0, |m| m + 1);
    let ids: Vec<u32> = (0..nv as u32).collect();
    let mut mesh = assemble(
        positions.to_vec(),
        comp,
        n_components,
        &faces,
        groups.edge_corners.len(),
        &ids,
    )?;
    // Unreferenced vertices were given no halfedge: they are dead slots.
    mesh.live_vertices = mesh.vertex_he.iter().filter(|h| h.is_valid()).count();
    Ok(mesh)
}

/// Links halfedges for consistently oriented faces `(vertices, edge of each side
/// v0v1, v1v2, v2v0)`. `orig_id` maps vertex ids back to input ids for errors.
fn assemble(
    positions: Vec<DVec3>,
    vertex_component: Vec<u32>,
    n_components: u32,
    faces: &[([u32; 3], [u32; 3])],
    n_edges: usize,
    orig_id: &[u32],
) -> Result<HalfedgeMesh, MeshError> {
    let nv = positions.len();
    let nh = 2 * n_edges;
    let mut he_next = vec![HalfedgeId::INVALID; nh];
    let mut he_tail = vec![VertexId::INVALID; nh];
    let mut he_face = vec![FaceId::INVALID; nh];
    let mut face_he = Vec::with_capacity(faces.len());
    for (f, (verts, edges)) in faces.iter().enumerate() {
        let mut hs = [HalfedgeId::INVALID; 3];
        for i in 0..3 {
            let e = EdgeId(edges[i]);
            let h0 = e.halfedge();
            let h = if !he_tail[h0.idx()].is_valid() {
                h0
            } else {
                h0.twin()
            };
            if he_tail[h.idx()].is_valid() || he_tail[h0.idx()] == VertexId(verts[i]) {
                // Both sides traverse the edge the same way.
                return Err(MeshError::NonOrientable { triangle: f });
            }
            he_tail[h.idx()] = VertexId(verts[i]);
            he_face[h.idx()] = FaceId(f as u32);
            hs[i] = h;
        }
        for i in 0..3 {
            he_next[hs[i].idx()] = hs[(i + 1) % 3];
        }
        face_he.push(hs[0]);
    }
    // Boundary halfedges: the unused twin of each single-sided edge.
    let mut boundary_out = vec![HalfedgeId::INVALID; nv];
    for e in 0..n_edges {
        let (h0, h1) = (HalfedgeId(2 * e as u32), HalfedgeId(2 * e as u32 + 1));
        if he_tail[h1.idx()].is_valid() {
            continue;
        }
        let head = he_tail[he_next[h0.idx()].idx()];
        he_tail[h1.idx()] = head;
        if boundary_out[head.idx()].is_valid() {
            return Err(MeshError::NonManifoldVertex {
                vertex: orig_id[head.idx()],
                fans: 2,
            });
        }
        boundary_out[head.idx()] = h1;
    }
    for e in 0..n_edges {
        let h1 = HalfedgeId(2 * e as u32 + 1);
        if he_face[h1.idx()].is_valid() {
            continue;
        }
        let head = he_tail[h1.twin().idx()];
        he_next[h1.idx()] = boundary_out[head.idx()];
    }
    let mut vertex_he = vec![HalfedgeId::INVALID; nv];
    let mut out_count = vec![0u32; nv];
    for (h, tail) in he_tail.iter().enumerate() {
        let t = tail.idx();
        out_count[t] += 1;
        if !vertex_he[t].is_valid() {
            vertex_he[t] = HalfedgeId(h as u32);
        }
    }
    for v in 0..nv {
        if boundary_out[v].is_valid() {
            vertex_he[v] = boundary_out[v];
        }
    }
    let live_vertices = vertex_he.iter().filter(|h| h.is_valid()).count();
    let mesh = HalfedgeMesh {
        positions,
        vertex_he,
        vertex_component,
        he_next,
        he_tail,
        he_face,
        face_he,
        live_vertices,
        live_edges: n_edges,
        live_faces: faces.len(),
        n_components,
    };
    // Fans: one orbit must reach every edge at the vertex, else it is a bowtie.
    for v in 0..nv {
        let start = mesh.vertex_he[v];
        if !start.is_valid() {
            continue;
        }
        let steps = mesh.outgoing(VertexId(v as u32)).count() as u32;
        if steps != out_count[v] {
            let fans = count_fans(&mesh, v as u32);
            return Err(MeshError::NonManifoldVertex {
                vertex: orig_id[v],
                fans,
            });
        }
    }
    Ok(mesh)
}

fn count_fans(mesh: &HalfedgeMesh, v: u32) -> usize {
    let out: Vec<HalfedgeId> = (0..mesh.he_tail.len() as u32)
        .map(HalfedgeId)
        .filter(|&h| mesh.he_tail[h.idx()] == VertexId(v))
        .collect();
    let mut seen = vec![false; out.len()];
    let mut fans = 0;
    for i in 0..out.len() {
        if seen[i] {
            continue;
        }
        fans += 1;
        let mut h = out[i];
        loop {
            if let Some(j) = out.iter().position(|&o| o == h) {
                if seen[j] {
                    break;
                }
                seen[j] = true;
            }
            h = mesh.he_next[h.twin().idx()];
        }
    }
    fans
}
