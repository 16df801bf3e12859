//! Writers for the 3RScan / RIO10 model files (docs/README.md §3, §11): `mesh.obj` + `mesh.refined.mtl` +
//! `mesh.refined_0.png`, and the labels PLY (`labels.ply`).
//!
//! Vertex order: when the model has [`Model::source_index`] (an OBJ whose vertices were split at
//! UV seams), the OBJ `v` lines and the PLY vertices are written once per *source position*, in
//! source order, so the OBJ and the PLY have the same vertices in the same order, as 3RScan v2
//! guarantees, and the OBJ loader joins them by index. Otherwise one position is
//! written per model vertex. UVs are written once per model vertex (`vt`), with `v` flipped back to
//! OBJ's bottom-left origin.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use glam::Vec3;

use crate::error::{Error, Result};
use crate::model::Model;

/// File name of the OBJ written by [`Model::save_obj`].
const OBJ_NAME: &str = "mesh.obj";
/// File name of the MTL written by [`Model::save_obj`].
const MTL_NAME: &str = "mesh.refined.mtl";
/// File name of the texture written by [`Model::save_obj`].
const TEXTURE_NAME: &str = "mesh.refined_0.png";

/// The source positions of a model: `(positions, per-vertex position index)`.
///
/// With `source_index`, position `k` is the position of the first vertex whose source index is
/// `k`; source indices no vertex refers to get the origin (they are not referenced by faces).
fn source_positions(m: &Model) -> (Vec<Vec3>, Vec<u32>, Vec<usize>) {
    match &m.source_index {
        Some(src) if src.len() == m.positions.len() => {
            let n = src.iter().map(|&s| s as usize + 1).max().unwrap_or(0);
            let mut pos = vec![Vec3::ZERO; n];
            // first[k] = the model vertex that provides source position k.
            let mut first = vec![usize::MAX; n];
            for (v, &s) in src.iter().enumerate() {
                if first[s as usize] == usize::MAX {
                    first[s as usize] = v;
                    pos[s as usize] = m.positions[v];
                }
            }
            (pos, src.clone(), first)
        }
        _ => {
            let n = m.positions.len();
            (m.positions.clone(), (0..n as u32).collect(), (0..n).collect())
        }
    }
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |e| Error::io(path, e)
}

fn create(path: &Path) -> Result<BufWriter<File>> {
    Ok(BufWriter::with_capacity(1 << 20, File::create(path).map_err(io_err(path))?))
}

/// A false colour per instance id (0 → black), the kind RIO10 label PLYs carry.
fn false_color(id: u32) -> [u8; 3] {
    if id == 0 {
        return [0, 0, 0];
    }
    let h = id.wrapping_mul(0x9E37_79B1).rotate_left(13).wrapping_mul(0x85EB_CA6B);
    [(h >> 24) as u8 | 0x20, (h >> 16) as u8 | 0x20, (h >> 8) as u8 | 0x20]
}

impl Model {
    /// Writes the model into `dir` (created if missing) with 3RScan/RIO10 names: `mesh.obj`
    /// (`mtllib mesh.refined.mtl`, `usemtl`, `v`, `vt`, `f v/vt`), `mesh.refined.mtl`
    /// (`map_Kd mesh.refined_0.png`) and `mesh.refined_0.png` when the model is textured; an
    /// untextured model gets `mesh.obj` alone with `f v` faces. Vertex colours and instance ids are
    /// not written here (see [`Model::save_labels_ply`]). Positions are written per source
    /// position when [`Model::source_index`] is set (see the module docs).
    pub fn save_obj(&self, dir: &Path) -> Result<()> {
        self.validate()?;
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let obj_path = dir.join(OBJ_NAME);
        let textured = self.uvs.is_some() && self.texture.is_some();
        let (pos, src, _) = source_positions(self);
        let mut w = create(&obj_path)?;
        let mut write = || -> std::io::Result<()> {
            writeln!(w, "# relocbench: {} positions, {} triangles", pos.len(), self.triangles.len())?;
            if textured {
                writeln!(w, "mtllib {MTL_NAME}")?;
            }
            for p in &pos {
                writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
            }
            if textured {
                for uv in self.uvs.as_ref().expect("textured") {
                    writeln!(w, "vt {} {}", uv.x, 1.0 - uv.y)?;
                }
                writeln!(w, "usemtl mesh_material")?;
                for t in &self.triangles {
                    let [a, b, c] = t.map(|i| i as usize);
                    writeln!(
                        w,
                        "f {}/{} {}/{} {}/{}",
                        src[a] + 1,
                        a + 1,
                        src[b] + 1,
                        b + 1,
                        src[c] + 1,
                        c + 1
                    )?;
                }
            } else {
                for t in &self.triangles {
                    let [a, b, c] = t.map(|i| src[i as usize] + 1);
                    writeln!(w, "f {a} {b} {c}")?;
                }
            }
            w.flush()
        };
        write().map_err(io_err(&obj_path))?;
        if textured {
            let mtl_path = dir.join(MTL_NAME);
            let mut m = create(&mtl_path)?;
            (|| -> std::io::Result<()> {
                writeln!(m, "newmtl mesh_material")?;
                writeln!(m, "Ka 1 1 1\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1")?;
                writeln!(m, "map_Kd {TEXTURE_NAME}")?;
                m.flush()
            })()
            .map_err(io_err(&mtl_path))?;
            self.texture.as_ref().expect("textured").save_png(dir.join(TEXTURE_NAME))?;
        }
        Ok(())
    }

    /// Writes a RIO10 `labels.ply` (ASCII, or binary little-endian when `binary`): vertex `x y z`
    /// float, `red green blue` uchar (false colours per instance), `objectId` ushort (the
    /// instance id, 0 when the model has none), `globalId` ushort (= `objectId`), `NYU40 Eigen13
    /// RIO27` uchar (0: the model carries no semantic classes), and faces as
    /// `list uchar int vertex_indices`. Vertices are in the order of [`Model::save_obj`]'s `v`
    /// lines; a source position shared by several vertices (a UV seam) takes the id of the first.
    /// Fails when an instance id exceeds 65535.
    pub fn save_labels_ply(&self, path: &Path, binary: bool) -> Result<()> {
        self.validate()?;
        let (pos, src, first) = source_positions(self);
        let ids: Vec<u16> = first
            .iter()
            .map(|&v| {
                let id = match (&self.instance_ids, v) {
                    (Some(ids), v) if v != usize::MAX => ids[v],
                    _ => 0,
                };
                u16::try_from(id).map_err(|_| {
                    Error::invalid(
                        path.display().to_string(),
                        format!("instance id {id} does not fit the ushort objectId"),
                    )
                })
            })
            .collect::<Result<_>>()?;
        let mut w = create(path)?;
        let format = if binary { "binary_little_endian" } else { "ascii" };
        let mut write = || -> std::io::Result<()> {
            write!(
                w,
                "ply\nformat {format} 1.0\ncomment relocbench labels\nelement vertex {}\n\
                 property float x\nproperty float y\nproperty float z\n\
                 property uchar red\nproperty uchar green\nproperty uchar blue\n\
                 property ushort objectId\nproperty ushort globalId\n\
                 property uchar NYU40\nproperty uchar Eigen13\nproperty uchar RIO27\n\
                 element face {}\nproperty list uchar int vertex_indices\nend_header\n",
                pos.len(),
                self.triangles.len()
            )?;
            for (p, &id) in pos.iter().zip(&ids) {
                let c = false_color(id as u32);
                if binary {
                    let mut rec = [0u8; 12 + 3 + 4 + 3];
                    rec[0..4].copy_from_slice(&p.x.to_le_bytes());
                    rec[4..8].copy_from_slice(&p.y.to_le_bytes());
                    rec[8..12].copy_from_slice(&p.z.to_le_bytes());
                    rec[12..15].copy_from_slice(&c);
                    rec[15..17].copy_from_slice(&id.to_le_bytes());
                    rec[17..19].copy_from_slice(&id.to_le_bytes());
                    w.write_all(&rec)?;
                } else {
                    writeln!(w, "{} {} {} {} {} {} {id} {id} 0 0 0", p.x, p.y, p.z, c[0], c[1], c[2])?;
                }
            }
            for t in &self.triangles {
                let [a, b, c] = t.map(|i| src[i as usize] as i32);
                if binary {
                    let mut rec = [0u8; 13];
                    rec[0] = 3;
                    rec[1..5].copy_from_slice(&a.to_le_bytes());
                    rec[5..9].copy_from_slice(&b.to_le_bytes());
                    rec[9..13].copy_from_slice(&c.to_le_bytes());
                    w.write_all(&rec)?;
                } else {
                    writeln!(w, "3 {a} {b} {c}")?;
                }
            }
            w.flush()
        };
        write().map_err(io_err(path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn source_positions_dedup() {
        let m = Model {
            positions: vec![Vec3::X, Vec3::Y, Vec3::X, Vec3::Z],
            triangles: vec![[0, 1, 3], [2, 1, 3]],
            source_index: Some(vec![0, 1, 0, 2]),
            ..Default::default()
        };
        let (pos, src, first) = source_positions(&m);
        assert_eq!(pos, vec![Vec3::X, Vec3::Y, Vec3::Z]);
        assert_eq!(src, vec![0, 1, 0, 2]);
        assert_eq!(first, vec![0, 1, 3]);
    }
}
