//! HGF's labelled foam files (sdsgisd/HGF, Ishida et al. 2017): `NAME.obj` holds the
//! triangles and `NAME_flabel.txt` beside it the regions on each face's two sides:
//!
//! ```text
//! 11        region count, the outside air (0) included
//! 9972      face count, equal to the OBJ's
//! 7 0       per face, in OBJ order: a b, the normal pointing from a into b
//! ```
//!
//! The OBJ is parsed here rather than by the plain OBJ reader (`obj.rs`) because it
//! fan-triangulates polygons, which would shift every face after a polygon against its
//! label line; here a face must be a triangle. Like the other readers this one never
//! welds or repairs, so the labels keep meaning what HGF wrote.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use super::atomic::{self, AtomicWriteError};
use super::{check_soup, obj, MeshIoError};
use crate::foam::LabelledSoup;
use crate::TriangleSoup;

/// The label file HGF pairs with `obj`: `dir/NAME.obj` → `dir/NAME_flabel.txt`.
pub fn label_path(obj: &Path) -> PathBuf {
    let mut name = obj.file_stem().unwrap_or_default().to_os_string();
    name.push("_flabel.txt");
    obj.with_file_name(name)
}

/// Reads `NAME.obj` with its `NAME_flabel.txt` and checks the foam invariants
/// ([`LabelledSoup::validate`]). A missing label file is an error naming it.
pub fn load_labelled_obj(path: &Path) -> Result<LabelledSoup, MeshIoError> {
    let labels_at = label_path(path);
    if !labels_at.is_file() {
        if !path.exists() {
            return Err(MeshIoError::NotFound {
                path: path.to_path_buf(),
            });
        }
        return Err(MeshIoError::LabelsMissing {
            path: labels_at,
            obj: path.to_path_buf(),
        });
    }
    let bytes = std::fs::read(path).map_err(|e| MeshIoError::io(path, e))?;
    if bytes.is_empty() {
        return Err(MeshIoError::Empty {
            path: path.to_path_buf(),
        });
    }
    let soup = read_triangles(path, &bytes)?;
    check_soup(path, &soup)?;
    let text = std::fs::read(&labels_at).map_err(|e| MeshIoError::io(&labels_at, e))?;
    let (regions, labels) = parse_labels(&labels_at, &String::from_utf8_lossy(&text), path, &soup)?;
    let foam = LabelledSoup {
        soup,
        labels,
        regions,
    };
    foam.validate().map_err(|source| MeshIoError::Foam {
        line: source.face().map(|f| f + 3),
        path: labels_at,
        source,
    })?;
    Ok(foam)
}

/// Writes `path` (an OBJ at full f64 precision) and its `NAME_flabel.txt`.
///
/// Each file is replaced atomically. The OBJ is written and synced to its temporary
/// first, then the label file is replaced, then the OBJ renamed into place, so a full
/// disk leaves the old pair intact and a crash can only fall between two renames.
/// Only the per-face checks ([`LabelledSoup::check_labels`]) are enforced: a foam
/// whose regions do not close can still be saved, e.g. to inspect a failed step.
pub fn save_labelled_obj(path: &Path, foam: &LabelledSoup) -> Result<(), MeshIoError> {
    check_soup(path, &foam.soup)?;
    foam.check_labels()
        .map_err(|e| MeshIoError::InvalidOutput {
            path: path.to_path_buf(),
            detail: e.to_string(),
        })?;
    let labels_at = label_path(path);
    let mut labels = String::with_capacity(foam.labels.len() * 6 + 16);
    let _ = writeln!(labels, "{}", foam.regions);
    let _ = writeln!(labels, "{}", foam.labels.len());
    for [a, b] in &foam.labels {
        let _ = writeln!(labels, "{a} {b}");
    }
    let text = obj::write(&foam.soup, None);
    atomic::write_via(path, |tmp| {
        let mut file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(tmp)
            .and_then(|mut f| f.write_all(text.as_bytes()).map(|()| f))
            .map_err(|e| MeshIoError::io(path, e))?;
        file.flush().map_err(|e| MeshIoError::io(path, e))?;
        file.sync_all().map_err(|e| MeshIoError::io(path, e))?;
        atomic::write(&labels_at, labels.as_bytes())
    })
    .map_err(|e| match e {
        AtomicWriteError::Io(e) => MeshIoError::io(path, e),
        AtomicWriteError::Write(e) => e,
    })
}

/// `v` and `f` lines only; a face must have exactly three corners (`i`, `i/t`,
/// `i//n` or `i/t/n`, negative = relative), so face k is label line k + 3.
fn read_triangles(path: &Path, bytes: &[u8]) -> Result<TriangleSoup, MeshIoError> {
    let text = String::from_utf8_lossy(bytes);
    let mut soup = TriangleSoup::default();
    for (number, line) in text.lines().enumerate() {
        let bad = |detail: String| MeshIoError::Obj {
            path: path.to_path_buf(),
            line: number + 1,
            detail,
        };
        let content = line.split('#').next().unwrap_or("");
        let mut tokens = content.split_whitespace();
        match tokens.next() {
            Some("v") => {
                let values: Vec<&str> = tokens.collect();
                soup.positions
                    .push(obj::parse_vertex(&values).map_err(bad)?);
            }
            Some("f") => {
                let corners: Vec<&str> = tokens.collect();
                if corners.len() != 3 {
                    return Err(bad(format!(
                        "face has {} corners; a labelled foam needs triangles, one per label line",
                        corners.len()
                    )));
                }
                let count = soup.positions.len();
                let mut t = [0u32; 3];
                for (slot, token) in t.iter_mut().zip(&corners) {
                    *slot = obj::parse_corner(token, count).map_err(bad)?;
                }
                soup.triangles.push(t);
            }
            _ => {}
        }
    }
    Ok(soup)
}

/// The label file's region count and per-face pairs, with every per-face check done
/// here so that errors name the line.
fn parse_labels(
    path: &Path,
    text: &str,
    obj: &Path,
    soup: &TriangleSoup,
) -> Result<(u32, Vec<[u32; 2]>), MeshIoError> {
    let bad = |line: usize, detail: String| MeshIoError::Labels {
        path: path.to_path_buf(),
        line,
        detail,
    };
    let integer = |line: usize, token: &str| {
        token
            .parse::<u32>()
            .map_err(|_| bad(line, format!("{token:?} is not a non-negative integer")))
    };
    let lines: Vec<&str> = text.lines().collect();
    // Trailing blank lines are harmless; anything else after the labels is not.
    let end = lines
        .iter()
        .rposition(|l| !l.trim().is_empty())
        .map_or(0, |i| i + 1);
    let fields = |index: usize, want: usize, what: &str| -> Result<Vec<&str>, MeshIoError> {
        let Some(line) = lines[..end].get(index) else {
            return Err(bad(index + 1, format!("file ends before {what}")));
        };
        let tokens: Vec<&str> = line.split_whitespace().collect();
        if tokens.len() != want {
            return Err(bad(
                index + 1,
                format!("expected {want} field(s) ({what}), found {}", tokens.len()),
            ));
        }
        Ok(tokens)
    };
    let regions = integer(1, fields(0, 1, "the region count")?[0])?;
    let faces = soup.triangles.len();
    let declared = integer(2, fields(1, 1, "the face count")?[0])?;
    if declared as usize != faces {
        return Err(bad(
            2,
            format!(
                "face count {declared} disagrees with the {faces} triangles of {}",
                obj.display()
            ),
        ));
    }
    let mut labels = Vec::with_capacity(faces);
    for face in 0..faces {
        let index = face + 2;
        let line = index + 1;
        if index >= end {
            return Err(bad(
                line,
                format!("file ends after {face} of {faces} face labels"),
            ));
        }
        let tokens = fields(
            index,
            2,
            &format!("the regions on the two sides of face {face}"),
        )?;
        let pair = [integer(line, tokens[0])?, integer(line, tokens[1])?];
        if let Some(&region) = pair.iter().find(|&&r| r >= regions) {
            return Err(bad(
                line,
                format!("face {face}: region {region} is out of range (the file declares {regions} regions)"),
            ));
        }
        if pair[0] == pair[1] {
            return Err(bad(
                line,
                format!("face {face} has region {} on both sides", pair[0]),
            ));
        }
        labels.push(pair);
    }
    if end > faces + 2 {
        return Err(bad(
            faces + 3,
            format!("unexpected content after the {faces} face labels"),
        ));
    }
    Ok((regions, labels))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn label_path_sits_beside_the_obj() {
        assert_eq!(
            label_path(Path::new("a/b/6bubbles.obj")),
            PathBuf::from("a/b/6bubbles_flabel.txt")
        );
    }

    #[test]
    fn polygons_are_rejected_with_their_line() {
        let e = read_triangles(
            Path::new("q.obj"),
            b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n",
        )
        .unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.starts_with("q.obj: line 5: face has 4 corners"),
            "{msg}"
        );
    }
}
