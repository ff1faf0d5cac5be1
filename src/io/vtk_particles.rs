//! VTK XML unstructured-grid files of DEM particles (one vertex per particle), readable by
//! ParaView; view them with the Point Gaussian representation scaled by `radius`.

use crate::io::vtk_grid::export_xml;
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

/// Write `frame` to `path` (.vtu, zlib-compressed binary, little endian).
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
        version: Version::new_xml(1, 0),
        title: String::new(),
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
    export_xml(vtk, path, "granflow DEM particles")
        .map_err(|e| anyhow::anyhow!("{}: cannot write VTK file: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector3};

    #[test]
    fn frame_reads_back_with_all_fields() {
        // Round trip through vtkio's reader: 3 disks → 3 points (z = 0) and the five arrays.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.vtu");
        let x = vec![
            Vector2::new(0.5, 1.0),
            Vector2::new(2.0, 3.0),
            Vector2::new(4.0, 0.25),
        ];
        let v = vec![Vector2::new(1.0, 0.0); 3];
        let w = vec![Vector3::new(0.0, 0.0, 2.0); 3];
        let f = vec![Vector2::zeros(); 3];
        let frame = ParticleFrame {
            x: &x,
            v: &v,
            w: &w,
            f: &f,
            radius: &[0.5, 0.7, 0.5],
            contacts: &[0, 1, 1],
        };
        write_vtu(&path, &frame).unwrap();
        let vtk = Vtk::import(&path).unwrap();
        let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
            panic!("not an unstructured grid")
        };
        let vtkio::model::Piece::Inline(piece) = &pieces[0] else {
            panic!("piece not inline")
        };
        assert_eq!(piece.points.len(), 9);
        let names: Vec<String> = piece
            .data
            .point
            .iter()
            .map(|a| match a {
                Attribute::DataArray(d) => d.name.clone(),
                Attribute::Field { name, .. } => name.clone(),
            })
            .collect();
        for n in [
            "radius",
            "velocity",
            "angular_velocity",
            "contact_force",
            "contacts",
        ] {
            assert!(names.iter().any(|m| m == n), "{n} missing in {names:?}");
        }
    }
}
