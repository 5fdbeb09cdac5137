// Mesh types shared by all stages.
#pragma once

#include <Eigen/Dense>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <vector>

namespace xparam {

struct DoubleTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
};
/// Half-edge mesh for topological work (OpenMesh, double precision).
using TriMesh = OpenMesh::TriMesh_ArrayKernelT<DoubleTraits>;

/// Indexed triangle mesh. V: #V by 3 vertex positions; F: #F by 3 vertex indices per face,
/// counter-clockwise seen from outside.
struct Mesh {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  int num_vertices() const { return static_cast<int>(V.rows()); }
  int num_faces() const { return static_cast<int>(F.rows()); }
};

/// Builds the half-edge mesh; vertex i and face f keep their indices. Throws AlgorithmError if
/// OpenMesh refuses a face (non-manifold input: validate first).
TriMesh to_openmesh(const Mesh& mesh);
/// Back to indexed form (deleted elements must have been garbage-collected).
Mesh from_openmesh(const TriMesh& mesh);

/// Total surface area.
double surface_area(const Mesh& mesh);
/// Mean length of the face edges (each interior edge counted once per face; 0 without faces).
double mean_edge_length(const Mesh& mesh);
/// Axis-aligned bounding-box diagonal length.
double bbox_diagonal(const Mesh& mesh);
/// Signed enclosed volume (positive for outward-oriented closed meshes).
double signed_volume(const Mesh& mesh);

}  // namespace xparam
