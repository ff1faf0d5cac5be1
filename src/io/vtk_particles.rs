//! VTK XML unstructured-grid files of DEM particles (one vertex per particle), readable by
//! ParaView; view them with the Point Gaussian representation scaled by `radius`.

use nalgebra::SVector;
use std::path::Path;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, IOBuffer, UnstructuredGridPiece,
    Version, VertexNumbers, Vtk,
};

/// One frame of particle data; 2D vectors are written with z = 0.
pub struct ParticleFrame<'a, const D: usize> {
    pub x: &'a [SVector<f64, D>],
    pub v: &'a [SVector<f64, D>],
    pub w: &'a [nalgebra::Vector3<f64>],
    pub f: &'a [SVector<f64, D>],
    pub radius: &'a [f64],
    pub contacts: &'a [u32],
}

fn as3<const D: usize>(v: &[SVector<f64, D>]) -> Vec<f64> {
    v.iter()
        .flat_map(|x| [x[0], x[1], if D == 3 { x[2] } else { 0.0 }])
        .collect()
}

/// Write `frame` to `path` (.vtu, binary, little endian).
pub fn write_vtu<const D: usize>(path: &Path, frame: &ParticleFrame<'_, D>) -> anyhow::Result<()> {
    let n = frame.x.len() as u64;
    let point_data = vec![
        Attribute::scalars("radius", 1).with_data(frame.radius.to_vec()),
        Attribute::vectors("velocity").with_data(as3(frame.v)),
        Attribute::vectors("angular_velocity").with_data(
            frame
                .w
                .iter()
                .flat_map(|w| [w[0], w[1], w[2]])
                .collect::<Vec<f64>>(),
        ),
        Attribute::vectors("contact_force").with_data(as3(frame.f)),
        Attribute::scalars("contacts", 1).with_data(frame.contacts.to_vec()),
    ];
    let vtk = Vtk {
        version: Version::new((1, 0)),
        title: String::from("granflow DEM particles"),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: IOBuffer::F64(as3(frame.x)),
            cells: Cells {
                cell_verts: VertexNumbers::XML {
                    connectivity: (0..n).collect(),
                    offsets: (1..=n).collect(),
                },
                types: vec![CellType::Vertex; n as usize],
            },
            data: Attributes {
                point: point_data,
                cell: Vec::new(),
            },
        }),
    };
    vtk.export(path)
        .map_err(|e| anyhow::anyhow!("{}: cannot write VTK file: {e}", path.display()))
}
