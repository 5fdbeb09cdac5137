// Face adjacency of a triangle mesh and the topology of face subsets (connected components,
// boundary loops, Euler characteristic, fans around a vertex), used by the segmentation.
#pragma once

#include <array>
#include <vector>

#include "common/mesh.h"

namespace xparam {

struct FaceGraph {
  /// #F: adj[f][k] is the face across edge (F(f,k), F(f,k+1)), or -1 on a mesh boundary.
  std::vector<std::array<int, 3>> adj;
  /// #V: faces incident to each vertex (ascending).
  std::vector<std::vector<int>> vertex_faces;
  /// #V: vertices joined to each vertex by an edge (ascending).
  std::vector<std::vector<int>> vertex_neighbors;
};

/// Builds the adjacency. Throws AlgorithmError("build_face_graph: ...") for an edge shared by
/// more than two faces or used twice in the same direction (the mesh must be a consistently
/// oriented manifold, as load_mesh guarantees).
FaceGraph build_face_graph(const Mesh& mesh);

/// Corner (0..2) of vertex v in face f, or -1.
int corner_of(const Mesh& mesh, int f, int v);

/// The next face around vertex v after f, turning in the direction of the face's orientation
/// (the face across f's edge that ends at v); -1 at a mesh boundary.
int next_face_around(const Mesh& mesh, const FaceGraph& g, int f, int v);

/// Faces around vertex v in rotation order starting at `start` (one full turn; stops at a mesh
/// boundary).
std::vector<int> faces_around(const Mesh& mesh, const FaceGraph& g, int v, int start);

/// Edge-connected components of the faces with in[f] != 0: per face its component id (-1 for
/// faces not in the set), components numbered by their smallest face.
std::vector<int> face_components(const FaceGraph& g, const std::vector<char>& in, int* count);

/// Boundary loops of the face set: each loop lists vertices in the order of the set's boundary
/// half-edges (the set lies to the left), rotated to start at its smallest vertex id; loops are
/// ordered by that first vertex. At a vertex touched by several fans the walk stays in the fan
/// it came from.
std::vector<std::vector<int>> boundary_loops(const Mesh& mesh, const FaceGraph& g,
                                             const std::vector<char>& in);

/// Topology of a face set.
struct FaceSetTopology {
  int faces = 0, edges = 0, vertices = 0;
  int components = 0;
  int boundaries = 0;            ///< boundary loops
  int euler = 0;                 ///< V - E + F
  int genus = 0;                 ///< (2 * components - euler - boundaries) / 2
  int nonmanifold_vertices = 0;  ///< vertices where the set's faces form several fans
};
FaceSetTopology face_set_topology(const Mesh& mesh, const FaceGraph& g,
                                  const std::vector<char>& in);

/// Number of separate fans of set faces around vertex v (0 if none touches v, 1 for a disk or
/// half-disk neighbourhood).
int fan_count(const Mesh& mesh, const FaceGraph& g, const std::vector<char>& in, int v);

}  // namespace xparam
