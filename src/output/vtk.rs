//! VTK XML frames for ParaView: the grid as `.vti`, membranes and particles
//! as `.vtp` polygons, and a `.pvd` collection indexing them by time.
//!
//! The data are binary, appended after the XML header and compressed with
//! zlib in 64 KiB blocks (`compressor="vtkZLibDataCompressor"`,
//! `header_type="UInt64"`), the layout VTK's own XML writers produce and
//! its readers (ParaView, `vtkXMLImageDataReader`, meshio) load. The XML is
//! written by hand: the format is small and stable, and a VTK dependency
//! would cost more build time than this file. Against the ASCII files of
//! earlier versions a frame is 3.8 times smaller on a developed flow and
//! far smaller on a smooth one, and quicker to write (VALIDATION.md,
//! "Outputs"). zlib at level 1 (fast): the float data of a developed flow
//! compress little more at higher levels, and a frame of a large grid
//! should not cost steps.

use std::fmt::Write as _;
use std::io::{self, Write as _};
use std::path::{Path, PathBuf};

use flate2::Compression;
use flate2::write::ZlibEncoder;
use glam::DVec2;
use rayon::prelude::*;

use super::{Writer, write_atomic};
use crate::error::SimError;
use crate::sim::Simulation;

/// Boundary points drawn per particle outline.
const PARTICLE_OUTLINE: usize = 64;

/// Uncompressed bytes per compressed block (VTK's readers take any size).
pub const BLOCK: usize = 1 << 16;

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

/// One VTK XML file being built: the header's text and the appended,
/// compressed data its arrays point into.
struct VtkFile {
    xml: String,
    data: Vec<u8>,
}

impl VtkFile {
    /// `<VTKFile type="kind">` with the binary layout's attributes.
    fn new(kind: &str) -> Self {
        VtkFile {
            xml: format!(
                "<?xml version=\"1.0\"?>\n<VTKFile type=\"{kind}\" version=\"1.0\" \
                 byte_order=\"LittleEndian\" header_type=\"UInt64\" \
                 compressor=\"vtkZLibDataCompressor\">\n"
            ),
            data: Vec::new(),
        }
    }

    /// A `DataArray` of `comps` components whose little-endian values are
    /// `bytes`, compressed into the appended data.
    fn array(&mut self, vtk_type: &str, name: &str, comps: usize, bytes: &[u8]) {
        let _ = writeln!(
            self.xml,
            "<DataArray type=\"{vtk_type}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" \
             format=\"appended\" offset=\"{}\"/>",
            self.data.len()
        );
        self.data.extend_from_slice(&compress(bytes));
    }

    fn f64s(&mut self, name: &str, comps: usize, values: impl Iterator<Item = f64>) {
        let bytes: Vec<u8> = values.flat_map(f64::to_le_bytes).collect();
        self.array("Float64", name, comps, &bytes);
    }

    fn i64s(&mut self, name: &str, values: impl Iterator<Item = i64>) {
        let bytes: Vec<u8> = values.flat_map(i64::to_le_bytes).collect();
        self.array("Int64", name, 1, &bytes);
    }

    /// The whole file: the header, then `_` and the raw appended data.
    fn finish(mut self) -> Vec<u8> {
        self.xml.push_str("<AppendedData encoding=\"raw\">\n_");
        let mut out = self.xml.into_bytes();
        out.extend_from_slice(&self.data);
        out.extend_from_slice(b"\n</AppendedData>\n</VTKFile>\n");
        out
    }
}

/// `bytes` as VTK's compressed-data layout: the header (UInt64: block
/// count, block size, the last block's size when partial else 0, then
/// each block's compressed size) and the zlib streams of the blocks, which
/// are compressed in parallel (each block's bytes depend on it alone, so
/// the file is the same for any thread count).
pub fn compress(bytes: &[u8]) -> Vec<u8> {
    let blocks: Vec<Vec<u8>> = bytes
        .par_chunks(BLOCK)
        .map(|b| {
            let mut z = ZlibEncoder::new(Vec::with_capacity(b.len() / 2), Compression::fast());
            // writing to a Vec cannot fail
            let _ = z.write_all(b);
            z.finish().unwrap_or_default()
        })
        .collect();
    let mut out =
        Vec::with_capacity(8 * (3 + blocks.len()) + blocks.iter().map(Vec::len).sum::<usize>());
    let head = [blocks.len(), BLOCK, bytes.len() % BLOCK];
    for v in head.into_iter().chain(blocks.iter().map(Vec::len)) {
        out.extend_from_slice(&(v as u64).to_le_bytes());
    }
    for b in &blocks {
        out.extend_from_slice(b);
    }
    out
}

fn vec3(v: &[DVec2]) -> impl Iterator<Item = f64> + '_ {
    v.iter().flat_map(|p| [p.x, p.y, 0.0])
}

/// The grid fields as VTK ImageData: velocity, force density and (with a
/// fluid solve) the pressure interpolated to the fine nodes.
pub fn grid_vti(sim: &Simulation) -> Vec<u8> {
    let d = &sim.res.domain;
    let f = &sim.res.fluid;
    let [nx, ny] = f.nodes;
    let mut file = VtkFile::new("ImageData");
    let _ = writeln!(
        file.xml,
        "<ImageData WholeExtent=\"0 {} 0 {} 0 0\" Origin=\"{} {} 0\" Spacing=\"{} {} 1\">\n\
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
    file.f64s("velocity", 3, vec3(&f.velocity));
    file.f64s("force_density", 3, vec3(&f.force));
    if !f.pressure.is_empty() {
        // the coarse P1 pressure at the fine nodes (its interpolant)
        let mut fine = vec![0.0; f.len()];
        f.mesh(d).prolong(&f.pressure, &mut fine);
        file.f64s("pressure", 1, fine.into_iter());
    }
    file.xml.push_str("</PointData>\n</Piece>\n</ImageData>\n");
    file.finish()
}

/// Closed polygons as VTK PolyData, with an id per polygon.
fn polygons_vtp(polys: &[Vec<DVec2>], ids: &[u32], point_data: &[(&str, Vec<DVec2>)]) -> Vec<u8> {
    let npts: usize = polys.iter().map(Vec::len).sum();
    let mut file = VtkFile::new("PolyData");
    let _ = writeln!(
        file.xml,
        "<PolyData>\n<Piece NumberOfPoints=\"{npts}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"{}\">\n<Points>",
        polys.len()
    );
    let all: Vec<DVec2> = polys.iter().flatten().copied().collect();
    file.f64s("points", 3, vec3(&all));
    file.xml.push_str("</Points>\n<PointData>\n");
    for (name, v) in point_data {
        file.f64s(name, 3, vec3(v));
    }
    file.xml.push_str("</PointData>\n<CellData>\n");
    let bytes: Vec<u8> = ids
        .iter()
        .flat_map(|id| (*id as i32).to_le_bytes())
        .collect();
    file.array("Int32", "id", 1, &bytes);
    file.xml.push_str("</CellData>\n<Polys>\n");
    file.i64s("connectivity", (0..npts as i64).into_iter());
    let offsets: Vec<i64> = polys
        .iter()
        .scan(0i64, |off, p| {
            *off += p.len() as i64;
            Some(*off)
        })
        .collect();
    file.i64s("offsets", offsets.into_iter());
    file.xml.push_str("</Polys>\n</Piece>\n</PolyData>\n");
    file.finish()
}

impl Writer for VtkWriter {
    fn write(&mut self, sim: &Simulation) -> Result<(), SimError> {
        // files named by the step they were written after
        let k = sim.res.clock.step;
        let mut files = Vec::new();
        let grid = format!("grid_{k:08}.vti");
        write_atomic(&self.dir.join(&grid), &grid_vti(sim))?;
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
            let f = format!("membranes_{k:08}.vtp");
            let text = polygons_vtp(&polys, &ids, &[("velocity", vel), ("force", force)]);
            write_atomic(&self.dir.join(&f), &text)?;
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
            let f = format!("particles_{k:08}.vtp");
            write_atomic(
                &self.dir.join(&f),
                &polygons_vtp(&polys, &ids, &[("velocity", vel)]),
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
