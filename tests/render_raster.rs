//! The rasterizer and cameras: exact coverage, the fill rule, depth order, framing, and
//! properties of whole renders (coverage of a sphere, anti-aliasing, two-sided lighting).

use meshsal::TriMesh;
use meshsal::mesh::generate::icosphere;
use meshsal::render::camera::{Camera, Projection, Up, View, parse_views};
use meshsal::render::image::Image;
use meshsal::render::raster::{self, Background, Colors, NO_FACE, RenderOptions, Renderer};

/// Brute-force point-in-triangle at pixel centres.
fn inside(p: [f64; 2], t: [[f64; 3]; 3]) -> bool {
    let e =
        |a: [f64; 3], b: [f64; 3]| (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
    let (e0, e1, e2) = (e(t[0], t[1]), e(t[1], t[2]), e(t[2], t[0]));
    (e0 > 0.0 && e1 > 0.0 && e2 > 0.0) || (e0 < 0.0 && e1 < 0.0 && e2 < 0.0)
}

#[test]
fn a_known_triangle_fills_exactly_the_pixels_whose_centres_it_contains() {
    let (w, h) = (40u32, 30u32);
    // No pixel centre lies on an edge of these triangles, so the expected set is unambiguous.
    let tris = [
        [[0.2, 0.1, 0.5], [30.3, 0.2, 0.5], [0.1, 25.7, 0.5]],
        [[35.9, 2.3, 0.5], [12.4, 27.1, 0.5], [5.2, 9.9, 0.5]],
        // Partly outside the image.
        [[-10.3, 5.1, 0.5], [50.2, 12.3, 0.5], [20.1, 45.7, 0.5]],
    ];
    for t in tris {
        let vis = raster::rasterize(&t, &[[0, 1, 2]], w, h).unwrap();
        let mut expected = 0;
        for y in 0..h {
            for x in 0..w {
                let want = inside([x as f64 + 0.5, y as f64 + 0.5], t);
                let got = vis.face[(y * w + x) as usize] == 0;
                assert_eq!(want, got, "pixel ({x},{y}) of {t:?}");
                expected += want as usize;
            }
        }
        assert!(expected > 100);
        // The reversed winding covers the same pixels (no culling).
        let vis2 = raster::rasterize(&t, &[[0, 2, 1]], w, h).unwrap();
        assert_eq!(vis.face, vis2.face);
    }
    // The right triangle (0,0),(10,0),(0,10): centres with x + y < 10 are strictly inside
    // (45 of them); the 10 centres on the hypotenuse go to it or to its neighbour.
    let t = [[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, 10.0, 0.0]];
    let vis = raster::rasterize(&t, &[[0, 1, 2]], 12, 12).unwrap();
    let n = vis.face.iter().filter(|&&f| f == 0).count();
    assert!((45..=55).contains(&n), "{n}");
}

#[test]
fn shared_edges_are_covered_exactly_once() {
    // A fan of 16 triangles around (16, 16) with rim vertices on pixel-centre lattice points,
    // so many pixel centres lie exactly on the shared edges; plus a quad split along its
    // diagonal through pixel centres.
    let mut v = vec![[16.5, 16.5, 0.0]];
    let rim: Vec<(f64, f64)> = (0..16)
        .map(|k| {
            let a = k as f64 / 16.0 * std::f64::consts::TAU;
            (
                (16.5 + 12.0 * a.cos()).round() + 0.5,
                (16.5 + 12.0 * a.sin()).round() + 0.5,
            )
        })
        .collect();
    for &(x, y) in &rim {
        v.push([x, y, 0.0]);
    }
    let faces: Vec<[usize; 3]> = (0..16).map(|k| [0, 1 + k, 1 + (k + 1) % 16]).collect();
    let (w, h) = (34u32, 34u32);
    let mut count = vec![0u32; (w * h) as usize];
    for f in &faces {
        let vis = raster::rasterize(&v, std::slice::from_ref(f), w, h).unwrap();
        for (c, &id) in count.iter_mut().zip(&vis.face) {
            *c += (id != NO_FACE) as u32;
        }
    }
    assert!(count.iter().all(|&c| c <= 1), "a pixel covered twice");
    // Every pixel centre strictly inside the fan's outline is covered.
    for y in 0..h {
        for x in 0..w {
            let p = [x as f64 + 0.5, y as f64 + 0.5];
            let strictly_in = faces.iter().any(|f| inside(p, [v[f[0]], v[f[1]], v[f[2]]]));
            if strictly_in {
                assert_eq!(count[(y * w + x) as usize], 1, "hole at ({x},{y})");
            }
        }
    }
    // The quad [2,10]² split along the diagonal: all 64 pixels exactly once.
    let q = [
        [2.0, 2.0, 0.0],
        [10.0, 2.0, 0.0],
        [10.0, 10.0, 0.0],
        [2.0, 10.0, 0.0],
    ];
    let vis = raster::rasterize(&q, &[[0, 1, 2], [0, 2, 3]], 12, 12).unwrap();
    let covered = vis.face.iter().filter(|&&f| f != NO_FACE).count();
    assert_eq!(covered, 64);
}

#[test]
fn nearer_triangles_win_whatever_the_order() {
    // Two overlapping triangles: face 0 at depth 0.2, face 1 at depth 0.8 (larger = nearer).
    let v = [
        [0.0, 0.0, 0.2],
        [20.0, 0.0, 0.2],
        [0.0, 20.0, 0.2],
        [2.0, 2.0, 0.8],
        [22.0, 2.0, 0.8],
        [2.0, 22.0, 0.8],
    ];
    for faces in [vec![[0, 1, 2], [3, 4, 5]], vec![[3, 4, 5], [0, 1, 2]]] {
        let vis = raster::rasterize(&v, &faces, 24, 24).unwrap();
        let near = faces.iter().position(|f| f[0] == 3).unwrap() as u32;
        let far = 1 - near;
        // Where both cover, the near one is seen.
        assert_eq!(vis.face[5 * 24 + 5], near);
        assert!((vis.depth[5 * 24 + 5] - 0.8).abs() < 1e-6);
        // Only the far one covers (1, 1).
        assert_eq!(vis.face[24 + 1], far);
    }
    // Interpenetrating: depth varies across x, the two planes cross at x = 10.
    let v = [
        [0.0, 0.0, 0.0],
        [20.0, 0.0, 1.0],
        [0.0, 20.0, 0.0],
        [0.0, 0.0, 1.0],
        [20.0, 0.0, 0.0],
        [0.0, 20.0, 1.0],
    ];
    let vis = raster::rasterize(&v, &[[0, 1, 2], [3, 4, 5]], 20, 20).unwrap();
    assert_eq!(vis.face[2 * 20 + 2], 1, "left: face 1 nearer");
    assert_eq!(vis.face[2 * 20 + 14], 0, "right: face 0 nearer");
}

#[test]
fn bad_indices_are_an_input_error() {
    let e = raster::rasterize(&[[0.0; 3]], &[[0, 1, 2]], 4, 4).unwrap_err();
    assert_eq!(e.kind, meshsal::ErrorKind::Input);
    let m = TriMesh::new(vec![[0.0; 3]], vec![[0, 0, 3]]);
    assert!(Renderer::new(&m, Colors::Uniform(raster::CLAY)).is_err());
    let empty = TriMesh::default();
    assert!(Renderer::new(&empty, Colors::Uniform(raster::CLAY)).is_err());
    let sphere = icosphere(1);
    let few = vec![[0u8; 3]; 3];
    let e = Renderer::new(&sphere, Colors::PerVertex(&few))
        .err()
        .unwrap();
    assert!(e.message.contains("3 vertex colors"), "{}", e.message);
}

#[test]
fn cameras_frame_the_whole_bounding_box() {
    let boxes = [
        ([-1.0, -2.0, -0.5], [3.0, 1.0, 0.25]),
        ([10.0, 10.0, 10.0], [10.5, 14.0, 11.0]),
        ([0.0, 0.0, 0.0], [1.0, 1.0, 0.0]), // flat
    ];
    let mut views = View::AXES.to_vec();
    views.extend(parse_views("orbit:30,20,orbit:-135;-60,orbit:0,90").unwrap());
    let projs = [
        Projection::Orthographic,
        Projection::Perspective { fov_deg: 30.0 },
        Projection::Perspective { fov_deg: 90.0 },
    ];
    for (lo, hi) in boxes {
        for &view in &views {
            for proj in projs {
                for up in [Up::PosY, Up::PosZ, Up::NegX] {
                    let (w, h) = (640u32, 480u32);
                    let cam = Camera::frame((lo, hi), view, up, proj, w, h, 1.05).unwrap();
                    let mut max_x: f64 = 0.0;
                    let mut max_y: f64 = 0.0;
                    for i in 0..8 {
                        let c = [
                            if i & 1 == 0 { lo[0] } else { hi[0] },
                            if i & 2 == 0 { lo[1] } else { hi[1] },
                            if i & 4 == 0 { lo[2] } else { hi[2] },
                        ];
                        let p = cam.project(c);
                        assert!(
                            p[0] >= 0.0 && p[0] <= w as f64 && p[1] >= 0.0 && p[1] <= h as f64,
                            "{view} {proj:?} {up:?}: corner {c:?} at {p:?}"
                        );
                        assert!((-1e-9..=1.0 + 1e-9).contains(&p[2]), "depth key {}", p[2]);
                        max_x = max_x.max((p[0] - w as f64 / 2.0).abs());
                        max_y = max_y.max((p[1] - h as f64 / 2.0).abs());
                    }
                    // Tight: the box touches the margin in x or in y.
                    let fill = (max_x / (w as f64 / 2.0)).max(max_y / (h as f64 / 2.0));
                    assert!(
                        fill > 0.9 / 1.05 && fill <= 1.0,
                        "{view} {proj:?}: fill {fill}"
                    );
                }
            }
        }
    }
}

#[test]
fn views_follow_the_documented_convention() {
    let bb = ([-1.0; 3], [1.0; 3]);
    let cam = |v: View, up: Up| {
        Camera::frame(bb, v, up, Projection::Orthographic, 100, 100, 1.0).unwrap()
    };
    let near = |c: &Camera, p: [f64; 3]| c.project(p)[2];
    // +y up: front looks from +z, right from +x, top from +y with the front at the bottom.
    let c = cam(View::Front, Up::PosY);
    assert!(near(&c, [0.0, 0.0, 1.0]) > near(&c, [0.0, 0.0, -1.0]));
    assert!(
        c.project([0.0, 1.0, 0.0])[1] < 50.0,
        "+y is up in the image"
    );
    assert!(
        c.project([1.0, 0.0, 0.0])[0] > 50.0,
        "+x is right in the front view"
    );
    let c = cam(View::Right, Up::PosY);
    assert!(near(&c, [1.0, 0.0, 0.0]) > near(&c, [-1.0, 0.0, 0.0]));
    let c = cam(View::Left, Up::PosY);
    assert!(near(&c, [-1.0, 0.0, 0.0]) > near(&c, [1.0, 0.0, 0.0]));
    let c = cam(View::Back, Up::PosY);
    assert!(near(&c, [0.0, 0.0, -1.0]) > near(&c, [0.0, 0.0, 1.0]));
    let c = cam(View::Top, Up::PosY);
    assert!(near(&c, [0.0, 1.0, 0.0]) > near(&c, [0.0, -1.0, 0.0]));
    assert!(
        c.project([0.0, 0.0, 1.0])[1] > 50.0,
        "front at the bottom of a top view"
    );
    let c = cam(View::Bottom, Up::PosY);
    assert!(near(&c, [0.0, -1.0, 0.0]) > near(&c, [0.0, 1.0, 0.0]));
    // +z up: the front looks from −y and +z is up in the image.
    let c = cam(View::Front, Up::PosZ);
    assert!(near(&c, [0.0, -1.0, 0.0]) > near(&c, [0.0, 1.0, 0.0]));
    assert!(c.project([0.0, 0.0, 1.0])[1] < 50.0);
    assert!(c.project([1.0, 0.0, 0.0])[0] > 50.0);
    // orbit:90,0 is the right view.
    let a = cam(
        View::Orbit {
            azimuth: 90.0,
            elevation: 0.0,
        },
        Up::PosY,
    );
    let b = cam(View::Right, Up::PosY);
    for k in 0..3 {
        assert!((a.back[k] - b.back[k]).abs() < 1e-12);
        assert!((a.up[k] - b.up[k]).abs() < 1e-12);
    }
    assert!("sideways".parse::<View>().is_err());
    assert!("orbit:1".parse::<View>().is_err());
    assert!("+q".parse::<Up>().is_err());
}

fn sphere_opts(size: u32) -> RenderOptions {
    RenderOptions {
        margin: 1.0,
        ..RenderOptions::square(size)
    }
}

#[test]
fn a_sphere_covers_a_disc_with_anti_aliased_edges() {
    let mesh = icosphere(5);
    let r = Renderer::new(&mesh, Colors::Uniform([200, 60, 60])).unwrap();
    let size = 200;
    let opts = RenderOptions {
        background: Background::Transparent,
        ..sphere_opts(size)
    };
    let img = r.render(View::Front, &opts).unwrap();
    // Coverage (alpha) sums to the disc's area π/4 of the image (the icosphere's silhouette is an
    // inscribed polygon, a fraction of a percent smaller).
    let area: f64 = img.pixels.iter().map(|p| p[3] as f64 / 255.0).sum();
    let frac = area / (size * size) as f64;
    assert!(
        frac < std::f64::consts::FRAC_PI_4 && frac > 0.99 * std::f64::consts::FRAC_PI_4,
        "covered fraction {frac}"
    );
    // Anti-aliasing: the rim has partly covered pixels, about one per rim pixel.
    let partial = img.pixels.iter().filter(|p| p[3] > 0 && p[3] < 255).count();
    let rim = std::f64::consts::PI * size as f64;
    assert!(partial as f64 > 0.8 * rim, "{partial} partial pixels");
    // Without supersampling there are none.
    let hard = r
        .render(
            View::Front,
            &RenderOptions {
                supersample: 1,
                ..opts
            },
        )
        .unwrap();
    assert_eq!(
        hard.pixels
            .iter()
            .filter(|p| p[3] > 0 && p[3] < 255)
            .count(),
        0
    );
    // On white, every pixel is the transparent render composited over white.
    let white = r.render(View::Front, &sphere_opts(size)).unwrap();
    for (w, t) in white.pixels.iter().zip(&img.pixels) {
        let o = meshsal::render::image::over(*t, 1.0, [255, 255, 255, 255]);
        for k in 0..3 {
            assert!(w[k].abs_diff(o[k]) <= 2, "{w:?} vs {o:?}");
        }
    }
}

#[test]
fn lighting_is_two_sided_and_front_lit() {
    let mesh = icosphere(4);
    let mut flipped = mesh.clone();
    for f in flipped.faces.iter_mut() {
        f.swap(1, 2);
    }
    let opts = sphere_opts(128);
    let a = raster::render(&mesh, Colors::Uniform([180, 180, 180]), View::Front, &opts).unwrap();
    let b = raster::render(
        &flipped,
        Colors::Uniform([180, 180, 180]),
        View::Front,
        &opts,
    )
    .unwrap();
    // Same picture whichever way the faces wind (within rounding).
    let diff = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| p[0].abs_diff(q[0]) as u32)
        .max()
        .unwrap();
    assert!(diff <= 2, "max difference {diff}");
    // The centre faces the headlight: brighter than a point near the rim.
    let centre = a.get(64, 64)[0];
    let rim = a.get(64, 6)[0];
    assert!(centre > rim + 40, "centre {centre} rim {rim}");
    assert!(centre > 150);
}

#[test]
fn transparent_background_and_per_face_colors() {
    let mesh = icosphere(3);
    let face_colors: Vec<[u8; 3]> = mesh
        .faces
        .iter()
        .map(|f| {
            let x: f64 = f.iter().map(|&i| mesh.vertices[i][0]).sum();
            if x > 0.0 { [255, 0, 0] } else { [0, 0, 255] }
        })
        .collect();
    let opts = RenderOptions {
        background: Background::Transparent,
        ..sphere_opts(100)
    };
    let img = raster::render(&mesh, Colors::PerFace(&face_colors), View::Front, &opts).unwrap();
    assert_eq!(img.get(0, 0)[3], 0, "corner transparent");
    let c = img.get(50, 50);
    assert_eq!(c[3], 255);
    let right = img.get(75, 50);
    let left = img.get(25, 50);
    assert!(right[0] > 100 && right[2] < 30, "{right:?}");
    assert!(left[2] > 100 && left[0] < 30, "{left:?}");
    // Round trip through PNG keeps the alpha channel.
    let png = img.encode_png().unwrap();
    assert_eq!(Image::decode_png(&png).unwrap(), img);
}

#[test]
fn perspective_shows_the_near_side_larger() {
    // A long box along z seen from the front in perspective: the near end's square outline is
    // larger than the far end's; orthographic shows them equal.
    let mut v = Vec::new();
    for &z in &[-3.0, 3.0] {
        for &(x, y) in &[(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            v.push([x, y, z]);
        }
    }
    // Only the end caps: the far one (z = −3) and the near one (z = 3), then the near cap alone.
    let mesh = TriMesh::new(v, vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]]);
    let far_only = TriMesh::new(mesh.vertices.clone(), vec![[0, 1, 2], [0, 2, 3]]);
    let count = |m: &TriMesh, proj: Projection| {
        // Frame both on the same box by keeping the unused cap's vertices in the bbox via a
        // degenerate face.
        let mut m = m.clone();
        m.faces.push([0, 4, 4]);
        m.faces.push([2, 6, 6]);
        let opts = RenderOptions {
            projection: proj,
            ..RenderOptions::square(100)
        };
        let img = raster::render(&m, Colors::Uniform([0, 0, 0]), View::Front, &opts).unwrap();
        img.pixels.iter().filter(|p| p[0] < 128).count()
    };
    let persp = Projection::Perspective { fov_deg: 40.0 };
    let near_cap = count(&mesh, persp); // the near cap hides the far one
    let far_cap = count(&far_only, persp);
    assert!(
        near_cap as f64 > 1.5 * far_cap as f64,
        "{near_cap} vs {far_cap}"
    );
    let o_near = count(&mesh, Projection::Orthographic);
    let o_far = count(&far_only, Projection::Orthographic);
    assert!((o_near as f64 - o_far as f64).abs() < 0.02 * o_near as f64);
}

#[test]
fn framing_on_the_vertices_is_tight_and_contains_them() {
    let mesh = meshsal::mesh::generate::demo();
    let r = Renderer::new(&mesh, Colors::Uniform(raster::CLAY)).unwrap();
    let opts = RenderOptions::square(300);
    for view in parse_views("front,left,top,orbit:35,25,orbit:-120,-40").unwrap() {
        for proj in [
            Projection::Orthographic,
            Projection::Perspective { fov_deg: 35.0 },
        ] {
            let opts = RenderOptions {
                projection: proj,
                ..opts
            };
            let cam = r.camera(view, &opts, 300, 300).unwrap();
            let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for &p in &mesh.vertices {
                let q = cam.project(p);
                assert!(q[0] >= 0.0 && q[0] <= 300.0 && q[1] >= 0.0 && q[1] <= 300.0);
                x0 = x0.min(q[0]);
                x1 = x1.max(q[0]);
                y0 = y0.min(q[1]);
                y1 = y1.max(q[1]);
            }
            // Tight: some vertex reaches the margin (perspective is centred on the box centre, so
            // measure from the image centre).
            let reach = [x0, x1, y0, y1]
                .iter()
                .map(|v| (v - 150.0).abs() / 150.0)
                .fold(0.0, f64::max);
            assert!(reach > 0.95 / opts.margin, "{view} {proj:?}: reach {reach}");
            if proj == Projection::Orthographic {
                // Centred.
                assert!(
                    ((x0 + x1) / 2.0 - 150.0).abs() < 1.0 && ((y0 + y1) / 2.0 - 150.0).abs() < 1.0
                );
            }
        }
    }
    // Axis views, orthographic: the same camera as framing the bounding box.
    let a = r.camera(View::Left, &opts, 300, 300).unwrap();
    let b = Camera::frame(
        r.bbox(),
        View::Left,
        Up::PosY,
        Projection::Orthographic,
        300,
        300,
        opts.margin,
    )
    .unwrap();
    assert!((a.focal - b.focal).abs() < 1e-9 * a.focal);
    for k in 0..3 {
        assert!((a.target[k] - b.target[k]).abs() < 1e-9);
    }
}

#[test]
fn creases_stay_sharp_under_smooth_shading() {
    // A cube: its 90° edges exceed the crease angle, so the front face is lit evenly (with
    // vertex normals averaged across the edges it would darken towards the corners).
    let v: Vec<[f64; 3]> = (0..8)
        .map(|i| {
            [
                (i & 1) as f64 * 2.0 - 1.0,
                ((i >> 1) & 1) as f64 * 2.0 - 1.0,
                ((i >> 2) & 1) as f64 * 2.0 - 1.0,
            ]
        })
        .collect();
    let quads = [
        [0, 1, 3, 2],
        [4, 6, 7, 5],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ];
    let faces: Vec<[usize; 3]> = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    let cube = TriMesh::new(v, faces);
    let (idx, normals) = raster::crease_normals(&cube, raster::CREASE_ANGLE);
    assert!(idx.iter().all(|&i| i != u32::MAX));
    for (f, &i) in idx.iter().enumerate() {
        let [a, b, c] = cube.faces[f].map(|k| cube.vertices[k]);
        let n = meshsal::mesh::cross(meshsal::mesh::sub(b, a), meshsal::mesh::sub(c, a));
        for corner in normals[i as usize] {
            let d = meshsal::mesh::dot(corner, n) / meshsal::mesh::norm(n);
            assert!(
                (d - 1.0).abs() < 1e-12,
                "corner normal = face normal on a cube"
            );
        }
    }
    let img = raster::render(
        &cube,
        Colors::Uniform([200, 200, 200]),
        View::Front,
        &RenderOptions::square(64),
    )
    .unwrap();
    let inner: Vec<u8> = (12..52)
        .flat_map(|y| (12..52).map(move |x| (x, y)))
        .map(|(x, y)| img.get(x, y)[0])
        .collect();
    let (lo, hi) = (*inner.iter().min().unwrap(), *inner.iter().max().unwrap());
    assert!(hi - lo <= 2, "front face shading varies {lo}..{hi}");
}
