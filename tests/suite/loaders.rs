//! Model loaders and writers (docs/rendering.md#models (§3)): round trips through the 3RScan/RIO10 files, PLY variants,
//! label joins, glTF, every malformed case's error message, and one GPU render of a loaded OBJ.

use relocbench_test_support as common;

use std::path::{Path, PathBuf};

use relocbench::glam::{Vec2, Vec3};
use relocbench::model::LoadWarning;
use relocbench::{ColorImage, Image, Intrinsics, Model, Pose, RenderOptions, Renderer, Targets};

/// A fresh, empty temp folder per test.
fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("relocbench-loaders-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(path: &Path, bytes: impl AsRef<[u8]>) {
    std::fs::write(path, bytes).unwrap();
}

/// The error message of a failing load, checked to contain every fragment.
#[track_caller]
fn load_err(path: &Path, fragments: &[&str]) -> String {
    let e = match Model::load(path) {
        Ok(m) => panic!("{} loaded ({} vertices) but should fail", path.display(), m.positions.len()),
        Err(e) => e.to_string(),
    };
    let file = path.file_name().unwrap().to_str().unwrap();
    assert!(e.contains(file), "error does not name the file {file}: {e}");
    for f in fragments {
        assert!(e.contains(f), "error lacks \"{f}\": {e}");
    }
    e
}

/// 4×4 texture, 2×2 blocks: top-left red, top-right green, bottom-left blue, bottom-right white.
fn block_texture() -> ColorImage {
    let mut t = Image::filled(4, 4, [0u8; 4]);
    for r in 0..4 {
        for c in 0..4 {
            *t.get_mut(c, r) = match (c < 2, r < 2) {
                (true, true) => [255, 0, 0, 255],
                (false, true) => [0, 255, 0, 255],
                (true, false) => [0, 0, 255, 255],
                (false, false) => [255, 255, 255, 255],
            };
        }
    }
    t
}

/// Two quads side by side at z = 2 (x ∈ [−1, 0] id 1 and [0, 1] id 2, y ∈ [−1, 1]), each mapping
/// the whole texture, so the two middle positions are split by a UV seam: 6 positions, 8 vertices.
fn seam_model() -> Model {
    let p = |x: f32, y: f32| Vec3::new(x, y, 2.0);
    // Vertices 0-3 left quad, 4-7 right quad; corners top-left, top-right, bottom-right, bottom-left
    // (image convention: y down, uv (0,0) top-left).
    let positions =
        vec![p(-1., -1.), p(0., -1.), p(0., 1.), p(-1., 1.), p(0., -1.), p(1., -1.), p(1., 1.), p(0., 1.)];
    let uv = [Vec2::new(0., 0.), Vec2::new(1., 0.), Vec2::new(1., 1.), Vec2::new(0., 1.)];
    Model {
        name: "seam".into(),
        positions,
        // First vertex of each triangle is an outer corner, so the triangle ids are 1 and 2.
        triangles: vec![[0, 1, 2], [0, 2, 3], [5, 6, 7], [5, 7, 4]],
        uvs: Some([uv, uv].concat()),
        texture: Some(block_texture()),
        instance_ids: Some(vec![1, 3, 3, 1, 3, 2, 2, 3]),
        // Positions: 0 (-1,-1), 1 (0,-1), 2 (0,1), 3 (-1,1), 4 (1,-1), 5 (1,1).
        source_index: Some(vec![0, 1, 2, 3, 1, 4, 5, 2]),
        ..Default::default()
    }
}

/// For each vertex of `a`, the vertex of `b` with the same position and uv.
#[track_caller]
fn assert_same_vertices(a: &Model, b: &Model) {
    assert_eq!(a.positions.len(), b.positions.len());
    assert_eq!(a.triangles.len(), b.triangles.len());
    let key = |m: &Model, i: usize| (m.positions[i], m.uvs.as_ref().map(|u| u[i]));
    let map: Vec<usize> = (0..a.positions.len())
        .map(|i| {
            (0..b.positions.len())
                .find(|&j| key(b, j) == key(a, i))
                .unwrap_or_else(|| panic!("vertex {i} {:?} missing", key(a, i)))
        })
        .collect();
    for (ta, tb) in a.triangles.iter().zip(&b.triangles) {
        assert_eq!(ta.map(|i| map[i as usize] as u32), *tb);
    }
    if let (Some(ia), Some(ib)) = (&a.instance_ids, &b.instance_ids) {
        for (i, &j) in map.iter().enumerate() {
            assert_eq!(ia[i], ib[j], "instance id of vertex {i}");
        }
    }
}

#[test]
fn obj_mtl_png_labels_round_trip() {
    for binary in [false, true] {
        let dir = tmp(&format!("obj-round-trip-{binary}"));
        let m = seam_model();
        m.save_obj(&dir).unwrap();
        m.save_labels_ply(&dir.join("labels.ply"), binary).unwrap();
        let obj = std::fs::read_to_string(dir.join("mesh.obj")).unwrap();
        assert!(obj.contains("mtllib mesh.refined.mtl") && obj.contains("usemtl"));
        assert_eq!(obj.lines().filter(|l| l.starts_with("v ")).count(), 6, "one v per source position");
        assert_eq!(obj.lines().filter(|l| l.starts_with("vt ")).count(), 8);
        let mtl = std::fs::read_to_string(dir.join("mesh.refined.mtl")).unwrap();
        assert!(mtl.contains("map_Kd mesh.refined_0.png"));

        let back = Model::load(dir.join("mesh.obj")).unwrap();
        assert_same_vertices(&m, &back);
        assert_eq!(back.texture.as_ref().unwrap(), m.texture.as_ref().unwrap());
        // source_index: vertices with the same position share the OBJ position index.
        let src = back.source_index.as_ref().unwrap();
        for i in 0..back.positions.len() {
            for j in 0..back.positions.len() {
                assert_eq!(src[i] == src[j], back.positions[i] == back.positions[j]);
            }
        }
        assert_eq!(src.iter().max(), Some(&5));
        // The labels PLY has the OBJ's vertices in the OBJ's order: joined by index (its own
        // fields are checked in src/model/ply.rs's unit tests).
        let labels = Model::load(dir.join("labels.ply")).unwrap();
        assert_eq!(labels.positions.len(), 6);
        let (by_index, warnings) = Model::load_with_report(dir.join("mesh.obj")).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        assert_eq!(by_index.instance_ids, back.instance_ids);
        // One more (far) label vertex: the nearest-vertex join gives the same ids, seams included,
        // and says so with both counts.
        let ids = labels.instance_ids.as_ref().unwrap();
        let mut text = ply_header(
            "ascii",
            &format!("{XYZ}property ushort objectId\n"),
            7,
            "property list uchar int vertex_indices",
            0,
        );
        for (p, id) in labels.positions.iter().zip(ids).chain([(&Vec3::splat(50.0), &99)]) {
            text += &format!("{} {} {} {id}\n", p.x, p.y, p.z);
        }
        write(&dir.join("labels.ply"), text);
        let (nearest, warnings) = Model::load_with_report(dir.join("mesh.obj")).unwrap();
        assert_eq!(
            warnings,
            [LoadWarning::NearestVertex {
                model: dir.join("mesh.obj"),
                labels: dir.join("labels.ply"),
                obj_positions: 6,
                ply_vertices: 7
            }]
        );
        assert_eq!(nearest.instance_ids, back.instance_ids);
    }
}

#[test]
fn untextured_obj_round_trip() {
    let dir = tmp("obj-plain");
    let m = common::cuboid(Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0), 4, [10, 20, 30, 255]);
    m.save_obj(&dir).unwrap();
    assert!(!dir.join("mesh.refined.mtl").exists());
    let back = Model::load(dir.join("mesh.obj")).unwrap();
    assert!(back.uvs.is_none() && back.texture.is_none() && back.instance_ids.is_none());
    assert_eq!(back.positions, m.positions);
    assert_eq!(back.triangles, m.triangles);
}

#[test]
fn obj_features_negative_indices_polygons_vertex_colours() {
    let dir = tmp("obj-features");
    write(
        &dir.join("a.obj"),
        "# comment\no thing\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 1 1 1\nvn 0 0 1\n\
         g grp\ns off\nf -4//1 -3//1 -2//1 -1//1\nv 9 9 9 0 0 0\n",
    );
    let m = Model::load(dir.join("a.obj")).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(m.positions.len(), 5, "every position is a vertex, referenced or not");
    assert_eq!(m.colors.as_ref().unwrap()[1], [0, 255, 0, 255]);
    assert_eq!(m.source_index, Some(vec![0, 1, 2, 3, 4]));
}

fn ply_header(format: &str, vertex_props: &str, n_v: usize, face_prop: &str, n_f: usize) -> String {
    format!(
        "ply\nformat {format} 1.0\nelement vertex {n_v}\n{vertex_props}element face {n_f}\n{face_prop}\nend_header\n"
    )
}

const XYZ: &str = "property float x\nproperty float y\nproperty float z\n";

/// Writes a 4-position OBJ (a unit square at z = 0, two triangles) into `dir`.
fn square_obj(dir: &Path) -> PathBuf {
    let path = dir.join("mesh.obj");
    write(&path, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n");
    path
}

#[test]
fn label_join_by_nearest_vertex_when_counts_differ() {
    let dir = tmp("join-nearest");
    let obj = square_obj(&dir);
    // 6 label vertices in another order, slightly displaced, plus two far decoys; ids tell which.
    let labels = [
        ([1.02f32, 1.01, 0.0], 13),
        ([5.0, 5.0, 5.0], 99),
        ([0.01, -0.02, 0.0], 10),
        ([0.0, 1.03, 0.01], 14),
        ([0.98, 0.0, -0.01], 11),
        ([0.5, 0.5, 3.0], 98),
    ];
    let mut s = ply_header(
        "ascii",
        &format!("{XYZ}property ushort objectId\n"),
        6,
        "property list uchar int vertex_indices",
        0,
    );
    for (p, id) in labels {
        s += &format!("{} {} {} {id}\n", p[0], p[1], p[2]);
    }
    let labels_path = dir.join("labels.instances.annotated.v2.ply");
    write(&labels_path, &s);
    let (m, warnings) = Model::load_with_report(&obj).unwrap();
    assert_eq!(m.instance_ids, Some(vec![10, 11, 13, 14]));
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    let text = warnings[0].to_string();
    assert!(
        text.contains("4 positions") && text.contains("6 vertices") && text.contains("nearest"),
        "{text}"
    );
    assert!(text.contains(&labels_path.display().to_string()), "{text}");
    // Same count: by index, even though positions disagree (3RScan v2 guarantees the order).
    let four = |props: &str, with_id: bool| {
        let mut t =
            ply_header("ascii", &format!("{XYZ}{props}"), 4, "property list uchar int vertex_indices", 0);
        for (p, id) in &labels[..4] {
            t += &format!(
                "{} {} {}{}\n",
                p[0],
                p[1],
                p[2],
                if with_id { format!(" {id}") } else { String::new() }
            );
        }
        t
    };
    write(&labels_path, four("property ushort objectId\n", true));
    let (m2, warnings) = Model::load_with_report(&obj).unwrap();
    assert_eq!(m2.instance_ids, Some(vec![13, 99, 10, 14]));
    assert!(warnings.is_empty(), "{warnings:?}");
    // No objectId property (hostile-input case 8): no ids, and a warning naming the PLY and objectId.
    write(&labels_path, four("property ushort objectJd\n", true));
    let (m3, warnings) = Model::load_with_report(&obj).unwrap();
    assert_eq!(m3.instance_ids, None);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(matches!(&warnings[0], LoadWarning::NoObjectIds { labels, .. } if *labels == labels_path));
    let text = warnings[0].to_string();
    assert!(text.contains(&labels_path.display().to_string()) && text.contains("objectId"), "{text}");
}

#[test]
fn label_join_by_index_from_labels_ply() {
    let dir = tmp("join-index");
    let obj = square_obj(&dir);
    let mut s = ply_header(
        "ascii",
        &format!("{XYZ}property ushort objectId\n"),
        4,
        "property list uchar int vertex_indices",
        0,
    );
    // Positions do not matter for the index join.
    for id in [5, 6, 7, 8] {
        s += &format!("9 9 9 {id}\n");
    }
    write(&dir.join("labels.ply"), s);
    assert_eq!(Model::load(&obj).unwrap().instance_ids, Some(vec![5, 6, 7, 8]));
}

// ---------------------------------------------------------------------------------------------
// glTF

fn base64(bytes: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A glTF document: mesh 0 (textured triangle), instanced by node 0 (translation 10 x) and its
/// child node 1 (scale 2); mesh 1 (a triangle with `_INSTANCE_ID` 7, COLOR_0 red, no indices) on
/// node 2. Returns (json, binary buffer). With `png`, the image is embedded in the buffer (GLB).
fn gltf_doc(png: Option<&[u8]>, buffer_uri: Option<String>) -> (String, Vec<u8>) {
    let mut b: Vec<u8> = Vec::new();
    let f32s = |b: &mut Vec<u8>, v: &[f32]| v.iter().for_each(|x| b.extend(x.to_le_bytes()));
    f32s(&mut b, &[0., 0., 0., 1., 0., 0., 0., 1., 0.]); // 0: pos0, 36
    f32s(&mut b, &[0., 0., 1., 0., 0., 1.]); // 36: uv0, 24
    [0u16, 1, 2].iter().for_each(|i| b.extend(i.to_le_bytes())); // 60: idx, 6
    b.extend([0, 0]);
    f32s(&mut b, &[0., 0., 5., 1., 0., 5., 0., 1., 5.]); // 68: pos1, 36
    f32s(&mut b, &[1., 0., 0., 1., 1., 0., 0., 1., 1., 0., 0., 1.]); // 104: colour, 48
    for _ in 0..3 {
        b.extend(7u16.to_le_bytes()); // 152: ids, stride 4
        b.extend([0, 0]);
    }
    // With an embedded PNG: image 0 reads buffer view 6.
    let (image, extra_view) = match png {
        Some(png) => {
            let off = b.len();
            b.extend(png);
            while !b.len().is_multiple_of(4) {
                b.push(0);
            }
            (
                r#"{"bufferView": 6, "mimeType": "image/png"}"#.to_string(),
                format!(r#", {{"buffer": 0, "byteOffset": {off}, "byteLength": {}}}"#, png.len()),
            )
        }
        None => (r#"{"uri": "tex.png"}"#.to_string(), String::new()),
    };
    let buffer = match buffer_uri {
        Some(uri) => format!(r#"{{"byteLength": {}, "uri": "{uri}"}}"#, b.len()),
        None => format!(r#"{{"byteLength": {}}}"#, b.len()),
    };
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": [0, 2]}}],
  "nodes": [
    {{"mesh": 0, "translation": [10, 0, 0], "children": [1]}},
    {{"mesh": 0, "scale": [2, 2, 2]}},
    {{"mesh": 1}}
  ],
  "meshes": [
    {{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "indices": 2, "material": 0}}]}},
    {{"primitives": [{{"attributes": {{"POSITION": 3, "COLOR_0": 4, "_INSTANCE_ID": 5}}}}]}}
  ],
  "materials": [{{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0}}}}}}],
  "textures": [{{"source": 0}}],
  "images": [{image}],
  "buffers": [{buffer}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 36}},
    {{"buffer": 0, "byteOffset": 36, "byteLength": 24}},
    {{"buffer": 0, "byteOffset": 60, "byteLength": 6}},
    {{"buffer": 0, "byteOffset": 68, "byteLength": 36}},
    {{"buffer": 0, "byteOffset": 104, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 152, "byteLength": 12, "byteStride": 4}}{extra_view}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
    {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}},
    {{"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"}},
    {{"bufferView": 3, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 5], "max": [1, 1, 5]}},
    {{"bufferView": 4, "componentType": 5126, "count": 3, "type": "VEC4"}},
    {{"bufferView": 5, "componentType": 5123, "count": 3, "type": "SCALAR"}}
  ]
}}"#
    );
    (json, b)
}

#[track_caller]
fn check_gltf_model(m: &Model) {
    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    assert_eq!(
        m.positions,
        vec![
            v(10., 0., 0.),
            v(11., 0., 0.),
            v(10., 1., 0.),
            v(10., 0., 0.),
            v(12., 0., 0.),
            v(10., 2., 0.),
            v(0., 0., 5.),
            v(1., 0., 5.),
            v(0., 1., 5.)
        ]
    );
    assert_eq!(m.triangles, vec![[0, 1, 2], [3, 4, 5], [6, 7, 8]]);
    // Per node with a mesh in traversal order (1, 2), then the _INSTANCE_ID attribute (7).
    assert_eq!(m.instance_ids, Some(vec![1, 1, 1, 2, 2, 2, 7, 7, 7]));
    let uvs = m.uvs.as_ref().unwrap();
    assert_eq!(&uvs[..3], &[Vec2::new(0., 0.), Vec2::new(1., 0.), Vec2::new(0., 1.)]);
    assert_eq!(uvs[6], Vec2::ZERO);
    let colors = m.colors.as_ref().unwrap();
    assert_eq!(colors[0], [128, 128, 128, 255], "no COLOR_0: default grey");
    assert_eq!(colors[7], [255, 0, 0, 255]);
    assert_eq!(m.texture.as_ref().unwrap(), &block_texture());
}

#[test]
fn gltf_with_data_uri_buffer_and_glb() {
    let dir = tmp("gltf");
    block_texture().save_png(dir.join("tex.png")).unwrap();
    let (_, bin) = gltf_doc(None, None);
    let (json, _) = gltf_doc(None, Some(format!("data:application/octet-stream;base64,{}", base64(&bin))));
    write(&dir.join("scene.gltf"), &json);
    check_gltf_model(&Model::load(dir.join("scene.gltf")).unwrap());

    // GLB: the image lives in the binary chunk.
    let png = std::fs::read(dir.join("tex.png")).unwrap();
    let (mut json, mut bin) = gltf_doc(Some(&png), None);
    while !json.len().is_multiple_of(4) {
        json.push(' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut glb = Vec::new();
    glb.extend(b"glTF");
    glb.extend(2u32.to_le_bytes());
    glb.extend((12 + 8 + json.len() as u32 + 8 + bin.len() as u32).to_le_bytes());
    glb.extend((json.len() as u32).to_le_bytes());
    glb.extend(b"JSON");
    glb.extend(json.as_bytes());
    glb.extend((bin.len() as u32).to_le_bytes());
    glb.extend(b"BIN\0");
    glb.extend(&bin);
    std::fs::remove_file(dir.join("tex.png")).unwrap();
    write(&dir.join("scene.glb"), &glb);
    check_gltf_model(&Model::load(dir.join("scene.glb")).unwrap());

    // A missing external buffer names the file.
    let (json, _) = gltf_doc(None, Some("nothere.bin".into()));
    write(&dir.join("broken.gltf"), &json);
    load_err(&dir.join("broken.gltf"), &[]);
    // Two different base-colour textures cannot be carried by one model.
    let (json, _) = gltf_doc(None, Some(format!("data:application/octet-stream;base64,{}", base64(&bin))));
    let two = json
        .replace(r#""_INSTANCE_ID": 5}}"#, r#""_INSTANCE_ID": 5, "TEXCOORD_0": 1}, "material": 1}"#)
        .replace(
            r#""materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]"#,
            r#""materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
                {"pbrMetallicRoughness": {"baseColorTexture": {"index": 1}}}]"#,
        )
        .replace(r#""textures": [{"source": 0}]"#, r#""textures": [{"source": 0}, {"source": 1}]"#)
        .replace(
            r#""images": [{"uri": "tex.png"}]"#,
            r#""images": [{"uri": "tex.png"}, {"uri": "tex2.png"}]"#,
        );
    assert_ne!(two, json);
    block_texture().save_png(dir.join("tex.png")).unwrap();
    block_texture().save_png(dir.join("tex2.png")).unwrap();
    write(&dir.join("two.gltf"), &two);
    load_err(&dir.join("two.gltf"), &["more than one base-colour texture"]);
    write(&dir.join("garbage.gltf"), "{ not json");
    load_err(&dir.join("garbage.gltf"), &["bad glTF"]);
}

// ---------------------------------------------------------------------------------------------
// Malformed inputs: every error names the file and the problem.

#[test]
fn malformed_ply_errors() {
    let dir = tmp("bad-ply");
    let p = dir.join("trunc_ascii.ply");
    write(&p, ply_header("ascii", XYZ, 3, "property list uchar int vertex_indices", 0) + "0 0 0\n1 0 0\n");
    load_err(&p, &["truncated", "vertex 2 of 3"]);

    let p = dir.join("trunc_binary.ply");
    let mut b =
        ply_header("binary_little_endian", XYZ, 3, "property list uchar int vertex_indices", 1).into_bytes();
    b.extend([0u8; 36]);
    b.extend([3u8, 0, 0, 0, 0, 1, 0]);
    write(&p, &b);
    load_err(&p, &["truncated", "face 0 of 1", "byte"]);

    let p = dir.join("range.ply");
    write(
        &p,
        ply_header("ascii", XYZ, 3, "property list uchar int vertex_indices", 2)
            + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 3\n",
    );
    load_err(&p, &["range.ply:14", "face 1", "index 3 out of range", "3 vertices"]);

    let p = dir.join("nan.ply");
    write(
        &p,
        ply_header("ascii", XYZ, 3, "property list uchar int vertex_indices", 1)
            + "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n",
    );
    load_err(&p, &["vertex 1", "non-finite"]);

    let p = dir.join("badnum.ply");
    write(
        &p,
        ply_header("ascii", XYZ, 3, "property list uchar int vertex_indices", 1)
            + "0 0 0\n1 0 0\n0 1.5.2 0\n",
    );
    load_err(&p, &["badnum.ply:12", "bad number \"1.5.2\""]);

    let p = dir.join("empty.ply");
    write(&p, ply_header("ascii", XYZ, 0, "property list uchar int vertex_indices", 0));
    load_err(&p, &["empty mesh"]);

    let p = dir.join("garbage.ply");
    write(&p, b"\x89PNG\r\n\x1a\n binary junk");
    load_err(&p, &["garbage.ply:1", "not a PLY file"]);

    let p = dir.join("noend.ply");
    write(&p, "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n");
    load_err(&p, &["no end_header"]);

    let p = dir.join("format.ply");
    write(&p, "ply\nformat binary_middle_endian 1.0\nend_header\n");
    load_err(&p, &["format.ply:2", "unsupported PLY format"]);

    let p = dir.join("noz.ply");
    write(
        &p,
        ply_header(
            "ascii",
            "property float x\nproperty float y\n",
            0,
            "property list uchar int vertex_indices",
            0,
        ),
    );
    load_err(&p, &["no scalar property \"z\""]);

    let p = dir.join("badtype.ply");
    write(
        &p,
        ply_header(
            "ascii",
            "property float x\nproperty quad y\n",
            0,
            "property list uchar int vertex_indices",
            0,
        ),
    );
    load_err(&p, &["badtype.ply:5", "unknown property type \"quad\""]);
}

#[test]
fn malformed_obj_errors() {
    let dir = tmp("bad-obj");
    let p = dir.join("range.obj");
    write(&p, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n");
    load_err(&p, &["range.obj:5", "position index 4 out of range"]);

    let p = dir.join("uvrange.obj");
    write(&p, "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/2\n");
    load_err(&p, &["uvrange.obj:5", "texture coordinate index 2 out of range"]);

    let p = dir.join("nan.obj");
    write(&p, "v 0 0 0\nv NaN 0 0\nv 0 1 0\nf 1 2 3\n");
    load_err(&p, &["nan.obj:2", "non-finite position"]);

    let p = dir.join("badnum.obj");
    write(&p, "v 0 0 0\nv 1 0,5 0\n");
    load_err(&p, &["badnum.obj:2", "bad number \"0,5\""]);

    let p = dir.join("empty.obj");
    write(&p, "# nothing here\nv 0 0 0\n");
    load_err(&p, &["empty mesh"]);

    let p = dir.join("nomtl.obj");
    write(&p, "mtllib missing.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n");
    load_err(&p, &["missing.mtl", "does not exist"]);

    let p = dir.join("notex.obj");
    write(&dir.join("notex.mtl"), "newmtl m\nKd 1 1 1\nmap_Kd textures/missing.png\n");
    write(&p, "mtllib notex.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nusemtl m\nf 1/1 2/1 3/1\n");
    let e = load_err(&p, &["missing.png", "does not exist"]);
    assert!(e.contains(&dir.join("textures").display().to_string()), "{e}");

    let p = dir.join("two.obj");
    block_texture().save_png(dir.join("a.png")).unwrap();
    block_texture().save_png(dir.join("b.png")).unwrap();
    write(&dir.join("two.mtl"), "newmtl a\nmap_Kd a.png\nnewmtl b\nmap_Kd b.png\n");
    write(&p, "mtllib two.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nusemtl a\nf 1/1 2/1 3/1\nusemtl b\nf 1/1 3/1 2/1\n");
    load_err(&p, &["2 different textures", "a.png", "b.png"]);

    let p = dir.join("badtex.obj");
    write(&dir.join("badtex.png"), "not a png");
    write(&dir.join("badtex.mtl"), "newmtl m\nmap_Kd badtex.png\n");
    write(&p, "mtllib badtex.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nusemtl m\nf 1/1 2/1 3/1\n");
    let e = Model::load(&p).unwrap_err().to_string();
    assert!(e.contains("badtex.png"), "{e}");

    // A broken labels PLY beside an OBJ is reported, not ignored.
    let sub = dir.join("labels");
    std::fs::create_dir_all(&sub).unwrap();
    let obj = square_obj(&sub);
    write(&sub.join("labels.ply"), "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n");
    let e = Model::load(&obj).unwrap_err().to_string();
    assert!(e.contains("labels.ply") && e.contains("end_header"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// GPU

/// Renders the written-and-reloaded seam model head-on: texture quadrants land where the UVs put
/// them (checks the v flip and the seam split) and ids come from labels.ply.
#[test]
fn gpu_renders_loaded_obj_with_texture_and_label_ids() {
    let dir = tmp("gpu");
    let m = seam_model();
    m.save_obj(&dir).unwrap();
    m.save_labels_ply(&dir.join("labels.ply"), true).unwrap();
    let loaded = Model::load(dir.join("mesh.obj")).unwrap();
    let r = Renderer::new(common::gpu(), RenderOptions::default());
    let gm = r.upload(&loaded).unwrap();
    // x = ±1 at z = 2 → columns 9.5 and 29.5; y likewise rows 9.5 and 29.5.
    let k = Intrinsics::new(20.0, 20.0, 19.5, 19.5, 40, 40);
    let img = r.render_images(&gm, &Pose::IDENTITY, &k, Targets::ALL).unwrap();
    let (color, ids) = (img.color.unwrap(), img.ids.unwrap());
    let near = |a: [u8; 4], b: [u8; 4]| a.iter().zip(b).all(|(x, y)| x.abs_diff(y) <= 1);
    let red = [255, 0, 0, 255];
    let green = [0, 255, 0, 255];
    let blue = [0, 0, 255, 255];
    let white = [255; 4];
    // Each half maps the whole texture; pure block regions are 0 ≤ u ≤ 0.375 and 0.625 ≤ u ≤ 1.
    for (c, r, want, id) in [
        (11, 12, red, 1),
        (17, 12, green, 1),
        (11, 27, blue, 1),
        (17, 27, white, 1),
        (21, 12, red, 2),
        (27, 12, green, 2),
        (21, 27, blue, 2),
        (28, 27, white, 2),
    ] {
        assert!(near(*color.get(c, r), want), "colour at ({c}, {r}): {:?} want {want:?}", color.get(c, r));
        assert_eq!(*ids.get(c, r), id, "id at ({c}, {r})");
    }
    assert_eq!(*ids.get(2, 2), 0);
    assert_eq!(*ids.get(35, 20), 0);
    let depth = img.depth.unwrap();
    assert!((depth.get(20, 20) - 2.0).abs() < 1e-5);
}

/// A glTF buffer URI that leads out of the model's folder (`../outside.bin`, an absolute path) is
/// refused naming the glTF file, the URI's path and "outside"; control: the same buffer inside the
/// folder loads.
#[test]
fn gltf_uris_outside_the_model_folder_are_refused() {
    let dir = tmp("gltf-confined");
    let model_dir = dir.join("model");
    std::fs::create_dir_all(&model_dir).unwrap();
    block_texture().save_png(model_dir.join("tex.png")).unwrap();
    let (_, bin) = gltf_doc(None, None);
    std::fs::write(model_dir.join("inside.bin"), &bin).unwrap();
    std::fs::write(dir.join("outside.bin"), &bin).unwrap();
    let (json, _) = gltf_doc(None, Some("inside.bin".into()));
    write(&model_dir.join("ok.gltf"), &json);
    check_gltf_model(&Model::load(model_dir.join("ok.gltf")).unwrap());
    let outside = dir.join("outside.bin");
    for uri in ["../outside.bin".to_string(), outside.display().to_string()] {
        let (json, _) = gltf_doc(None, Some(uri.clone()));
        let p = model_dir.join("bad.gltf");
        write(&p, &json);
        let e = Model::load(&p).unwrap_err().to_string();
        assert!(e.contains("bad.gltf") && e.contains("outside.bin") && e.contains("outside"), "{uri}: {e}");
    }
}
