// The curve skeleton of a mesh with its dense skeleton-to-surface map (schema xparam.skeleton/1).
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "common/json_io.h"

namespace xparam {

struct SkeletonNode {
  int id = 0;                      ///< equals the index in Skeleton::nodes
  Eigen::Vector3d position;        ///< inside the surface
  double radius = 0;               ///< mean distance to its surface vertices
  std::vector<int> vertices;       ///< surface vertices collapsed into this node (sorted)
};

/// A maximal chain of nodes between two feature nodes (terminal: degree 1, junction: degree >= 3).
/// For a skeleton that is a single cycle with no features, one branch starts and ends at node 0.
struct SkeletonBranch {
  int id = 0;
  std::vector<int> nodes;          ///< ordered, nodes.front() and nodes.back() are feature nodes
  std::vector<double> arc;         ///< arc length from nodes.front() at each node (arc[0] = 0)
  double length = 0;               ///< arc.back()
};

/// Where a surface vertex sits on the skeleton, continuously: branch + arc-length parameter.
struct SkeletonCoordinate {
  int branch = -1;
  double t = 0;                    ///< arc length from the branch's first node, in [0, length]
  Eigen::Vector3d point;           ///< the 3D point at (branch, t)
};

struct Skeleton {
  std::vector<SkeletonNode> nodes;
  std::vector<std::array<int, 2>> edges;  ///< node ids, each edge once, a < b
  std::vector<SkeletonBranch> branches;
  std::vector<int> terminals;      ///< node ids of degree 1, ascending
  std::vector<int> junctions;      ///< node ids of degree >= 3, ascending
  double D = 0;                    ///< length of the longest shortest path on the skeleton
  std::vector<int> vertex_node;    ///< per surface vertex (repaired mesh order): its node
  std::vector<int> vertex_branch;  ///< per surface vertex: its branch
  std::vector<SkeletonCoordinate> vertex_coord;  ///< per surface vertex: continuous coordinate
  int mesh_vertices = 0;           ///< vertex count of the (repaired) mesh it was computed on
  int mesh_faces = 0;

  /// The 3D point at arc length t on branch b (clamped to [0, length]).
  Eigen::Vector3d point_at(int branch, double t) const;
  /// Node degrees.
  std::vector<int> degrees() const;
};

/// Rebuilds terminals, junctions, branches (with arc lengths) and D from nodes and edges.
/// Deterministic: branches are ordered by (first feature node id, second node id).
void rebuild_skeleton_topology(Skeleton& skeleton);

json skeleton_to_json(const Skeleton& skeleton);
/// Parses and validates a skeleton document read from `path` (ids in range, array lengths
/// consistent). Throws InvalidInputError(path, ...).
Skeleton skeleton_from_json(const json& doc, const std::string& path);

constexpr int kSkeletonSchemaMajor = 1;

}  // namespace xparam
