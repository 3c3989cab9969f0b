//! VTK XML frames for ParaView: the grid as `.vti`, membranes and particles
//! as `.vtp` polygons, and a `.pvd` collection indexing them by time.
//!
//! ASCII data, written by hand (the format is small and stable; a VTK
//! dependency would cost more build time than this file).

use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};

use glam::DVec2;

use super::{Writer, write_atomic};
use crate::error::SimError;
use crate::sim::Simulation;

/// Boundary points drawn per particle outline.
const PARTICLE_OUTLINE: usize = 64;

pub struct VtkWriter {
    dir: PathBuf,
    frames: Vec<(f64, Vec<String>)>,
}

impl VtkWriter {
    pub fn create(run_dir: &Path) -> io::Result<Self> {
        let dir = run_dir.join("vtk");
        std::fs::create_dir_all(&dir)?;
        Ok(VtkWriter {
            dir,
            frames: Vec::new(),
        })
    }

    fn write_collection(&self) -> io::Result<()> {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
        );
        for (t, files) in &self.frames {
            for (part, f) in files.iter().enumerate() {
                let _ = writeln!(
                    s,
                    "<DataSet timestep=\"{t:e}\" part=\"{part}\" file=\"{f}\"/>"
                );
            }
        }
        s.push_str("</Collection>\n</VTKFile>\n");
        write_atomic(&self.dir.join("cellflow.pvd"), s.as_bytes())
    }
}

fn data_array(out: &mut String, name: &str, comps: usize, values: impl Iterator<Item = f64>) {
    let _ = write!(
        out,
        "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"ascii\">"
    );
    for v in values {
        let _ = write!(out, "{v} ");
    }
    out.push_str("</DataArray>\n");
}

fn vec3(v: &[DVec2]) -> impl Iterator<Item = f64> + '_ {
    v.iter().flat_map(|p| [p.x, p.y, 0.0])
}

/// The grid fields as VTK ImageData: velocity, force density and (with a
/// fluid solve) the pressure interpolated to the fine nodes.
pub fn grid_vti(sim: &Simulation) -> String {
    let d = &sim.res.domain;
    let f = &sim.res.fluid;
    let [nx, ny] = f.nodes;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"0.1\" byte_order=\"LittleEndian\">\n\
         <ImageData WholeExtent=\"0 {} 0 {} 0 0\" Origin=\"{} {} 0\" Spacing=\"{} {} 1\">\n\
         <Piece Extent=\"0 {} 0 {} 0 0\">\n<PointData Vectors=\"velocity\">",
        nx - 1,
        ny - 1,
        d.origin.x,
        d.origin.y,
        d.h,
        d.h,
        nx - 1,
        ny - 1
    );
    data_array(&mut s, "velocity", 3, vec3(&f.velocity));
    data_array(&mut s, "force_density", 3, vec3(&f.force));
    if !f.pressure.is_empty() {
        // the coarse P1 pressure at the fine nodes (its interpolant)
        let mut fine = vec![0.0; f.len()];
        f.mesh(d).prolong(&f.pressure, &mut fine);
        data_array(&mut s, "pressure", 1, fine.into_iter());
    }
    s.push_str("</PointData>\n</Piece>\n</ImageData>\n</VTKFile>\n");
    s
}

/// Closed polygons as VTK PolyData, with an id per polygon.
fn polygons_vtp(polys: &[Vec<DVec2>], ids: &[u32], point_data: &[(&str, Vec<DVec2>)]) -> String {
    let npts: usize = polys.iter().map(Vec::len).sum();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n\
         <PolyData>\n<Piece NumberOfPoints=\"{npts}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{}\">\n<Points>",
        polys.len()
    );
    let all: Vec<DVec2> = polys.iter().flatten().copied().collect();
    data_array(&mut s, "points", 3, vec3(&all));
    s.push_str("</Points>\n<PointData>\n");
    for (name, v) in point_data {
        data_array(&mut s, name, 3, vec3(v));
    }
    s.push_str("</PointData>\n<CellData>\n<DataArray type=\"Int32\" Name=\"id\" format=\"ascii\">");
    for id in ids {
        let _ = write!(s, "{id} ");
    }
    s.push_str("</DataArray>\n</CellData>\n<Polys>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">");
    for k in 0..npts {
        let _ = write!(s, "{k} ");
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">");
    let mut off = 0;
    for p in polys {
        off += p.len();
        let _ = write!(s, "{off} ");
    }
    s.push_str("</DataArray>\n</Polys>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    s
}

impl Writer for VtkWriter {
    fn write(&mut self, sim: &Simulation) -> Result<(), SimError> {
        let k = self.frames.len();
        let mut files = Vec::new();
        let grid = format!("grid_{k:06}.vti");
        write_atomic(&self.dir.join(&grid), grid_vti(sim).as_bytes())?;
        files.push(grid);

        let (mut polys, mut ids, mut vel, mut force) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        sim.for_each_cell(|id, m| {
            polys.push(m.positions.clone());
            ids.push(id.0);
            vel.extend_from_slice(&m.velocities);
            force.extend_from_slice(&m.forces);
        });
        if !polys.is_empty() {
            let f = format!("membranes_{k:06}.vtp");
            let text = polygons_vtp(&polys, &ids, &[("velocity", vel), ("force", force)]);
            write_atomic(&self.dir.join(&f), text.as_bytes())?;
            files.push(f);
        }
        let (mut polys, mut ids, mut vel) = (Vec::new(), Vec::new(), Vec::new());
        sim.for_each_particle(|id, p| {
            let outline = p.shape.outline(p.centre, p.angle, PARTICLE_OUTLINE);
            vel.extend(outline.iter().map(|x| {
                let r = *x - p.centre;
                p.velocity + DVec2::new(-r.y, r.x) * p.angular_velocity
            }));
            polys.push(outline);
            ids.push(id.0);
        });
        if !polys.is_empty() {
            let f = format!("particles_{k:06}.vtp");
            write_atomic(
                &self.dir.join(&f),
                polygons_vtp(&polys, &ids, &[("velocity", vel)]).as_bytes(),
            )?;
            files.push(f);
        }
        self.frames.push((sim.res.clock.time, files));
        Ok(self.write_collection()?)
    }

    /// The frames so far: (time as f64 bits, files).
    fn position(&mut self) -> Result<serde_json::Value, SimError> {
        let frames: Vec<(u64, &Vec<String>)> =
            self.frames.iter().map(|(t, f)| (t.to_bits(), f)).collect();
        Ok(serde_json::json!({ "frames": frames }))
    }

    fn resume(&mut self, at: &serde_json::Value) -> Result<(), String> {
        let frames: Vec<(u64, Vec<String>)> = at
            .get("frames")
            .cloned()
            .and_then(|v| serde_json::from_value(v).ok())
            .ok_or("the checkpoint has no VTK frame list")?;
        self.frames = frames
            .into_iter()
            .map(|(t, f)| (f64::from_bits(t), f))
            .collect();
        self.write_collection().map_err(|e| e.to_string())
    }
}
