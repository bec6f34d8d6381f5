use cubefilter::job::{load_input, LoadOptions};
use cubefilter::measure::scenes::add_sun;
use glam::DVec3;
fn main() {
    let sanitize = LoadOptions::default().sanitize;
    let mut scenes = vec![];
    for n in [
        "apartment",
        "bridge",
        "city",
        "dawn",
        "forest",
        "hall",
        "lab",
        "lobby",
        "night",
        "studio",
        "venice",
        "warehouse",
    ] {
        let p = format!("tests/data/hdri/{n}.exr");
        scenes.push((
            n.to_string(),
            load_input(std::path::Path::new(&p), Some(256), &sanitize)
                .unwrap()
                .0,
        ));
    }
    for (label, n, d) in [
        ("city+sun", "city", DVec3::new(0.3, 0.8, -0.5)),
        ("forest+lowsun", "forest", DVec3::new(-0.9, 0.15, 0.4)),
        ("venice+sun", "venice", DVec3::new(-0.4, 0.7, -0.6)),
    ] {
        let p = format!("tests/data/hdri/{n}.exr");
        let mut c = load_input(std::path::Path::new(&p), Some(256), &sanitize)
            .unwrap()
            .0;
        add_sun(&mut c, d, 1.0, [3e4, 2.9e4, 2.6e4]);
        scenes.push((label.to_string(), c));
    }
    for p in ["/tmp/forestsun.exr", "/tmp/citysun.exr"] {
        scenes.push((
            p.to_string(),
            load_input(std::path::Path::new(p), Some(256), &sanitize)
                .unwrap()
                .0,
        ));
    }
    for (name, c) in &scenes {
        let nn = (c.face_size * c.face_size) as usize;
        let om = cubefilter::geometry::cube::face_solid_angles(c.face_size);
        let e: Vec<(f64, f64)> = c
            .texels
            .iter()
            .enumerate()
            .map(|(i, t)| ((t[0].abs() + t[1].abs() + t[2].abs()) as f64, om[i % nn]))
            .collect();
        let total: f64 = e.iter().map(|(l, w)| l * w).sum();
        let mean = total / (4.0 * std::f64::consts::PI);
        let mut s = String::new();
        for k in [10.0, 30.0, 100.0, 300.0, 1000.0] {
            let sh: f64 = e
                .iter()
                .filter(|(l, _)| *l > k * mean)
                .map(|(l, w)| l * w)
                .sum::<f64>()
                / total;
            s += &format!(" {:>7.4}", sh);
        }
        println!("{name:>20} {s}");
    }
}
