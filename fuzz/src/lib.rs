//! What the mesh fuzz targets share: read the bytes as a file named `name` (the extension picks
//! the reader), then clean the mesh and build its topology report, with and without a vertex
//! limit. Any error must be one line that starts with the file name.

use meshsal::io::{ReadOptions, parse_mesh, parse_mesh_with};
use meshsal::mesh::clean::clean;
use meshsal::mesh::topology::MeshReport;
use std::path::Path;

fn check_error(name: &str, e: &meshsal::Error) {
    let msg = e.to_string();
    assert!(msg.starts_with(name), "names the file: {msg}");
    assert!(!msg.contains('\n'), "one line: {msg}");
    assert!(
        matches!(
            e.kind,
            meshsal::ErrorKind::Input | meshsal::ErrorKind::Resource
        ),
        "input or resource error: {msg}"
    );
}

/// Parses `data` as the mesh file `name`; on success cleans it and reports its topology.
pub fn mesh(name: &str, data: &[u8]) {
    let path = Path::new(name);
    match parse_mesh(path, data) {
        Ok(loaded) => {
            let m = &loaded.mesh;
            assert!(m.faces.iter().flatten().all(|&i| i < m.n_vertices()));
            assert!(m.vertices.iter().flatten().all(|x| x.is_finite()));
            let c = clean(m);
            assert_eq!(c.n_input_vertices(), m.n_vertices());
            assert!(
                c.mesh
                    .faces
                    .iter()
                    .flatten()
                    .all(|&i| i < c.mesh.n_vertices())
            );
            let _ = MeshReport::new(&c).to_string();
        }
        Err(e) => check_error(name, &e),
    }
    let limited = ReadOptions {
        max_vertices: Some(4),
    };
    if let Err(e) = parse_mesh_with(path, data, &limited) {
        check_error(name, &e);
    }
}
