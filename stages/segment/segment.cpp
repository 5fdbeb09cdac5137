#include "stages/segment/segment.h"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "common/color_maps.h"
#include "common/errors.h"
#include "common/log.h"
#include "stages/segment/face_graph.h"
#include "stages/segment/matching_points.h"
#include "stages/segment/part_regions.h"
#include "stages/segment/skeleton_cuts.h"

namespace xparam {
namespace {

std::string str(int x) { return std::to_string(x); }

Eigen::Vector3d vec3(const json& j, const std::string& path, const std::string& what) {
  if (!j.is_array() || j.size() != 3)
    throw InvalidInputError(path, what + " must be an array of 3 numbers");
  Eigen::Vector3d p;
  for (int k = 0; k < 3; ++k) {
    if (!j[static_cast<size_t>(k)].is_number())
      throw InvalidInputError(path, what + " must be an array of 3 numbers");
    p[k] = j[static_cast<size_t>(k)].get<double>();
  }
  if (!p.allFinite()) throw InvalidInputError(path, what + " is not finite");
  return p;
}

void check_options(const SegmentOptions& o) {
  auto bad = [](const std::string& what) { throw InvalidInputError("segment options", what); };
  if (!(o.min_terminal_length >= 0 && o.min_terminal_length < 1))
    bad("min_terminal_length must be in [0, 1)");
  if (!(o.min_terminal_share >= 0 && o.min_terminal_share < 1))
    bad("min_terminal_share must be in [0, 1)");
  if (!(o.min_internal_length >= 0 && o.min_internal_length < 1))
    bad("min_internal_length must be in [0, 1)");
  if (!(o.cut_position > 0 && o.cut_position < 1)) bad("cut_position must be in (0, 1)");
  if (!(o.hub_clearance >= 0 && o.hub_clearance <= 10)) bad("hub_clearance must be in [0, 10]");
  if (o.boundary_smoothing < 0) bad("boundary_smoothing must be >= 0");
  if (!(o.cut_snap >= 0 && o.cut_snap <= 5)) bad("cut_snap must be in [0, 5]");
  if (!(o.overlap >= 0 && o.overlap <= 5)) bad("overlap must be in [0, 5]");
  if (o.overlap_min_rings < 1) bad("overlap_min_rings must be >= 1");
  if (o.min_part_faces < 1) bad("min_part_faces must be >= 1");
  if (o.matching_points < 1 || o.matching_points > 2) bad("matching_points must be 1 or 2");
}

// A cut as chosen on the source: its point and the ends of the path it lies on.
struct SourceCut {
  CutPoint point;
  int path = -1;
  std::array<int, 2> ends = {-1, -1};
};

// The split of the other cuts made by each cut of a piece graph (the two sets of cuts on its
// two sides), as an unordered pair.
using Split = std::pair<std::vector<int>, std::vector<int>>;

std::vector<Split> cut_splits(const SkeletonPieces& p) {
  const int k = static_cast<int>(p.cut_sides.size());
  std::vector<std::vector<std::pair<int, int>>> adj(static_cast<size_t>(p.count));
  for (int c = 0; c < k; ++c) {
    const auto& s = p.cut_sides[static_cast<size_t>(c)];
    adj[static_cast<size_t>(s[0])].push_back({c, s[1]});
    adj[static_cast<size_t>(s[1])].push_back({c, s[0]});
  }
  std::vector<Split> out;
  for (int c = 0; c < k; ++c) {
    auto side = [&](int start) {
      std::vector<char> seen(static_cast<size_t>(p.count), 0);
      std::vector<int> stack{start};
      seen[static_cast<size_t>(start)] = 1;
      while (!stack.empty()) {
        const int x = stack.back();
        stack.pop_back();
        for (const auto& [e, y] : adj[static_cast<size_t>(x)])
          if (e != c && !seen[static_cast<size_t>(y)]) {
            seen[static_cast<size_t>(y)] = 1;
            stack.push_back(y);
          }
      }
      std::vector<int> cuts;
      for (int e = 0; e < k; ++e)
        if (e != c && seen[static_cast<size_t>(p.cut_sides[static_cast<size_t>(e)][0])])
          cuts.push_back(e);
      return cuts;
    };
    std::vector<int> a = side(p.cut_sides[static_cast<size_t>(c)][0]);
    std::vector<int> b = side(p.cut_sides[static_cast<size_t>(c)][1]);
    if (b < a) std::swap(a, b);
    out.push_back({a, b});
  }
  return out;
}

// Target piece -> source piece, or empty if the piece graphs cannot be identified.
std::vector<int> identify_pieces(const SkeletonPieces& ps, const SkeletonPieces& pt,
                                 const Skeleton& ss, const SkeletonMatch& match) {
  if (ps.count != pt.count) return {};
  const int n = ps.count, k = static_cast<int>(ps.cut_sides.size());
  auto incident = [&](const SkeletonPieces& p) {
    std::vector<std::vector<int>> inc(static_cast<size_t>(p.count));
    for (int c = 0; c < k; ++c)
      for (int s : p.cut_sides[static_cast<size_t>(c)]) inc[static_cast<size_t>(s)].push_back(c);
    for (auto& v : inc) {
      std::sort(v.begin(), v.end());
      v.erase(std::unique(v.begin(), v.end()), v.end());
    }
    return inc;
  };
  const auto is = incident(ps), it = incident(pt);
  // Votes: where each source piece's nodes land on the target, weighted by their vertices.
  std::vector<std::vector<double>> votes(static_cast<size_t>(n),
                                         std::vector<double>(static_cast<size_t>(n), 0.0));
  for (size_t v = 0; v < ss.nodes.size(); ++v) {
    const SkeletonPoint& img = match.source_to_target[v];
    if (img.branch < 0) continue;
    const int q = pt.piece(img.branch, img.t);
    const double w = 1.0 + static_cast<double>(ss.nodes[v].vertices.size());
    votes[static_cast<size_t>(ps.node_piece[v])][static_cast<size_t>(q)] += w;
  }
  std::map<std::vector<int>, std::vector<int>> gs, gt;
  for (int p = 0; p < n; ++p) gs[is[static_cast<size_t>(p)]].push_back(p);
  for (int q = 0; q < n; ++q) gt[it[static_cast<size_t>(q)]].push_back(q);
  std::vector<int> target_to_source(static_cast<size_t>(n), -1);
  for (const auto& [key, sp] : gs) {
    auto f = gt.find(key);
    if (f == gt.end() || f->second.size() != sp.size()) return {};
    const std::vector<int>& tq = f->second;
    std::vector<char> used_p(sp.size(), 0), used_q(tq.size(), 0);
    for (size_t round = 0; round < sp.size(); ++round) {
      double bv = -1;
      size_t bp = 0, bq = 0;
      for (size_t i = 0; i < sp.size(); ++i)
        for (size_t j = 0; j < tq.size(); ++j) {
          if (used_p[i] || used_q[j]) continue;
          const double v = votes[static_cast<size_t>(sp[i])][static_cast<size_t>(tq[j])];
          if (v > bv) {
            bv = v;
            bp = i;
            bq = j;
          }
        }
      used_p[bp] = used_q[bq] = 1;
      target_to_source[static_cast<size_t>(tq[bq])] = sp[bp];
    }
  }
  // Every cut must separate corresponding pieces.
  for (int c = 0; c < k; ++c) {
    std::array<int, 2> a = ps.cut_sides[static_cast<size_t>(c)];
    std::array<int, 2> b = {
        target_to_source[static_cast<size_t>(pt.cut_sides[static_cast<size_t>(c)][0])],
        target_to_source[static_cast<size_t>(pt.cut_sides[static_cast<size_t>(c)][1])]};
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    if (a != b) return {};
  }
  return target_to_source;
}

// Eccentricity of every node: its largest skeleton distance to the given tips.
std::vector<double> eccentricity(const Skeleton& s, const std::vector<int>& tips) {
  std::vector<double> ecc(s.nodes.size(), 0.0);
  for (int tip : tips) {
    int branch = -1;
    double t = 0;
    for (const auto& b : s.branches) {
      if (b.nodes.front() == tip) {
        branch = b.id;
        t = 0;
        break;
      }
      if (b.nodes.back() == tip) {
        branch = b.id;
        t = b.length;
        break;
      }
    }
    if (branch < 0) continue;
    const auto d = distances_from_point(s, branch, t);
    for (size_t i = 0; i < d.size(); ++i)
      if (std::isfinite(d[i])) ecc[i] = std::max(ecc[i], d[i]);
  }
  return ecc;
}

std::vector<int> piece_nodes(const SkeletonPieces& p, int piece, const std::vector<int>* map) {
  std::vector<int> out;
  for (size_t v = 0; v < p.node_piece.size(); ++v) {
    int q = p.node_piece[v];
    if (map) q = (*map)[static_cast<size_t>(q)];
    if (q == piece) out.push_back(static_cast<int>(v));
  }
  return out;
}

// The loop of `r` that belongs to cut c, or -1.
int loop_of_cut(const PartRegion& r, int c) {
  for (size_t i = 0; i < r.loop_cut.size(); ++i)
    if (r.loop_cut[i] == c) return static_cast<int>(i);
  return -1;
}

}  // namespace

json SegmentReport::to_json() const {
  return {{"filtered_tips", filtered_tips},
          {"main_paths", main_paths},
          {"dropped_cuts", dropped_cuts},
          {"band_triangles_removed", band_triangles_removed},
          {"fan_triangles_added", fan_triangles_added}};
}

UserMatchingPoints user_matching_points_from_json(const json& doc, const std::string& path) {
  UserMatchingPoints out;
  out.path = path;
  if (!doc.is_object()) throw InvalidInputError(path, "must be a JSON object with \"points\"");
  if (doc.contains("schema")) {
    const std::string tag = doc["schema"].is_string() ? doc["schema"].get<std::string>() : "";
    if (tag.rfind("xparam.matching_points/", 0) != 0)
      throw InvalidInputError(path,
                              "schema must be xparam.matching_points/1, found \"" + tag + "\"");
    if (tag != "xparam.matching_points/1")
      throw InvalidInputError(path, "schema " + tag + " is newer than this tool understands");
  }
  const json& pts = require_array(doc, path, "points");
  for (size_t i = 0; i < pts.size(); ++i) {
    const json& p = pts[i];
    const std::string where = "points[" + std::to_string(i) + "]";
    if (!p.is_object()) throw InvalidInputError(path, where + " must be an object");
    UserMatchingPoint u;
    if (!p.contains("part") || !p["part"].is_number_integer())
      throw InvalidInputError(path, where + " needs an integer \"part\"");
    u.part = p["part"].get<int>();
    if (u.part < 0) throw InvalidInputError(path, where + ".part must be >= 0");
    for (int side = 0; side < 2; ++side) {
      const std::string name = side == 0 ? "source" : "target";
      const bool has_v = p.contains(name + "_vertex"), has_p = p.contains(name + "_point");
      if (has_v == has_p)
        throw InvalidInputError(path, where + " needs exactly one of \"" + name +
                                          "_vertex\" and \"" + name + "_point\"");
      if (has_v) {
        const json& v = p[name + "_vertex"];
        if (!v.is_number_integer() || v.get<int>() < 0)
          throw InvalidInputError(path, where + "." + name + "_vertex must be a vertex id >= 0");
        (side == 0 ? u.source_vertex : u.target_vertex) = v.get<int>();
      } else {
        const Eigen::Vector3d x = vec3(p[name + "_point"], path, where + "." + name + "_point");
        if (side == 0) {
          u.has_source_point = true;
          u.source_point = x;
        } else {
          u.has_target_point = true;
          u.target_point = x;
        }
      }
    }
    out.points.push_back(u);
  }
  return out;
}

Segmentation run_segment(const SegmentOptions& o, const Mesh& source, const Mesh& target,
                         const Skeleton& ss, const Skeleton& ts, const SkeletonMatch& match,
                         const UserMatchingPoints* user, SegmentReport* report_out) {
  check_options(o);
  const std::string who = "run_segment";
  if (static_cast<int>(ss.vertex_coord.size()) != source.num_vertices())
    throw InvalidInputError(
        who, "the source skeleton maps " + str(static_cast<int>(ss.vertex_coord.size())) +
                 " vertices but the source mesh has " + str(source.num_vertices()));
  if (static_cast<int>(ts.vertex_coord.size()) != target.num_vertices())
    throw InvalidInputError(
        who, "the target skeleton maps " + str(static_cast<int>(ts.vertex_coord.size())) +
                 " vertices but the target mesh has " + str(target.num_vertices()));
  if (match.source_to_target.size() != ss.nodes.size())
    throw InvalidInputError(who, "the match maps " +
                                     str(static_cast<int>(match.source_to_target.size())) +
                                     " source nodes but the source skeleton has " +
                                     str(static_cast<int>(ss.nodes.size())));
  for (const auto& p : match.source_to_target)
    if (p.branch < 0 || p.branch >= static_cast<int>(ts.branches.size()))
      throw InvalidInputError(
          who, "the match maps a source node to target branch " + str(p.branch) + ", out of range");
  for (const auto& c : ss.vertex_coord)
    if (c.branch < 0 || c.branch >= static_cast<int>(ss.branches.size()))
      throw InvalidInputError(who, "a source vertex lies on a branch out of range");
  for (const auto& c : ts.vertex_coord)
    if (c.branch < 0 || c.branch >= static_cast<int>(ts.branches.size()))
      throw InvalidInputError(who, "a target vertex lies on a branch out of range");

  SegmentReport report;
  const std::clock_t start = std::clock();
  std::clock_t tick = start;
  auto phase = [&](const char* what) {
    const std::clock_t now = std::clock();
    log_verbose(std::string("segment: ") + what + ": " +
                std::to_string(static_cast<double>(now - tick) / CLOCKS_PER_SEC) + " s CPU (" +
                std::to_string(static_cast<double>(now - start) / CLOCKS_PER_SEC) + " s in total)");
    tick = now;
  };
  const FaceGraph gs = build_face_graph(source), gt = build_face_graph(target);
  const double edge_s = mean_edge_length(source), edge_t = mean_edge_length(target);

  phase("face graphs");
  // 1. Filtering.
  std::map<int, int> partner;
  for (const auto& p : match.pairs)
    if (p.source >= 0 && p.target >= 0) partner[p.source] = p.target;
  const FilteredSkeleton ft =
      filter_skeleton(ts, o.min_terminal_length, o.min_terminal_share, nullptr);
  const std::vector<int> sdeg = ss.degrees();
  const FilteredSkeleton fs =
      filter_skeleton(ss, o.min_terminal_length, o.min_terminal_share, [&](int tip) {
        if (!o.drop_unmatched || sdeg[static_cast<size_t>(tip)] != 1) return false;
        auto it = partner.find(tip);
        return it == partner.end() || !ft.kept(it->second);
      });
  report.filtered_tips = fs.removed_tips;
  report.main_paths = static_cast<int>(fs.paths.size());

  // 2. Cuts on the source.
  std::vector<int> tips;
  for (size_t v = 0; v < fs.degree.size(); ++v)
    if (fs.degree[v] == 1) tips.push_back(static_cast<int>(v));
  const std::vector<double> ecc = eccentricity(ss, tips);
  std::vector<SourceCut> cuts;
  for (size_t pi = 0; pi < fs.paths.size(); ++pi) {
    const SkeletonPath& p = fs.paths[pi];
    if (p.length <= 0) continue;
    std::vector<double> at;
    if (p.start == p.end) {
      at = {p.length / 3, 2 * p.length / 3};
    } else {
      if (!p.terminal && p.length < o.min_internal_length * ss.D) continue;
      int inner;
      const int ds = fs.degree[static_cast<size_t>(p.start)],
                de = fs.degree[static_cast<size_t>(p.end)];
      if (ds == 1 && de != 1)
        inner = p.end;
      else if (de == 1 && ds != 1)
        inner = p.start;
      else
        inner =
            ecc[static_cast<size_t>(p.end)] < ecc[static_cast<size_t>(p.start)] ? p.end : p.start;
      const double a0 =
          inner == p.start ? o.cut_position * p.length : (1 - o.cut_position) * p.length;
      at = {move_cut_off_hubs(ss, p, sdeg, a0, inner == p.start, o.hub_clearance)};
    }
    for (double a : at) {
      SourceCut c;
      c.point = cut_on_path(ss, p, a);
      c.path = static_cast<int>(pi);
      c.ends = {p.start, p.end};
      cuts.push_back(c);
    }
  }
  if (cuts.empty())
    throw AlgorithmError(who + ": the filtered source skeleton has no path to cut (" +
                         str(static_cast<int>(fs.paths.size())) +
                         " main paths); a closed surface needs at least one cut");

  // 3. Pieces on both skeletons, identified; cuts that do not agree are dropped.
  std::vector<CutPoint> cs, ct;
  SkeletonPieces ps, pt;
  std::vector<int> t2s;
  std::vector<int> fl_s, fl_t;
  while (true) {
    if (cuts.empty())
      throw AlgorithmError(who + ": no cut is consistent between the source and target skeletons");
    cs.clear();
    ct.clear();
    for (const auto& c : cuts) {
      cs.push_back(c.point);
      ct.push_back(transfer_cut(ss, ts, match, c.point));
    }
    ps = split_skeleton(ss, cs);
    pt = split_skeleton(ts, ct);
    const auto split_s = cut_splits(ps), split_t = cut_splits(pt);
    std::vector<int> bad;
    for (size_t c = 0; c < cuts.size(); ++c)
      if (split_s[c] != split_t[c]) bad.push_back(static_cast<int>(c));
    if (bad.empty()) {
      t2s = identify_pieces(ps, pt, ss, match);
      if (t2s.empty()) {
        // Same splits but no identification (e.g. different piece counts): drop the last cut.
        bad.push_back(static_cast<int>(cuts.size()) - 1);
      }
    }
    if (bad.empty()) {
      phase("skeleton pieces");
      // Surfaces.
      LabelCleanup cl_s, cl_t;
      fl_s = label_faces(source, gs, label_vertices(source, gs, ss, ps, o.boundary_smoothing),
                         ps.count, &cl_s);
      std::vector<int> vt = label_vertices(target, gt, ts, pt, o.boundary_smoothing);
      for (int& l : vt) l = t2s[static_cast<size_t>(l)];
      fl_t = label_faces(target, gt, vt, pt.count, &cl_t);
      log_verbose("segment: label cleanup: source " + str(cl_s.islands) + " island and " +
                  str(cl_s.teeth) + " tooth faces moved in " + str(cl_s.rounds) +
                  " rounds, target " + str(cl_t.islands) + " and " + str(cl_t.teeth) + " in " +
                  str(cl_t.rounds));
      phase("labels");
      if (o.cut_snap > 0) {
        // Snap every seam to the shortest edge loop around the limb nearby.
        for (int side = 0; side < 2; ++side) {
          const Mesh& m = side == 0 ? source : target;
          const FaceGraph& g = side == 0 ? gs : gt;
          std::vector<int>& fl = side == 0 ? fl_s : fl_t;
          const auto seams = cut_seams(m, g, fl, ps.cut_sides);
          const double min_band = 2.0 * (side == 0 ? edge_s : edge_t);
          int snapped = 0;
          for (size_t c = 0; c < cuts.size(); ++c) {
            const auto& sc = ps.cut_sides[c];
            std::string why;
            if (snap_seam_to_shortest_loop(m, g, fl, sc[0], sc[1],
                                           std::max(min_band, o.cut_snap * seams[c].radius),
                                           nullptr, nullptr, &why))
              ++snapped;
            else if (!why.empty())
              log_verbose(std::string("segment: ") + (side == 0 ? "source" : "target") +
                          " seam of cut " + str(static_cast<int>(c)) + " kept: " + why);
          }
          clean_face_labels(m, g, fl, ps.count);
          log_verbose(std::string("segment: ") + (side == 0 ? "source" : "target") + ": " +
                      str(snapped) + " of " + str(static_cast<int>(cuts.size())) +
                      " seams snapped to a shortest loop");
        }
      }
      phase("seam snapping");
      std::vector<int> count_s(static_cast<size_t>(ps.count), 0),
          count_t(static_cast<size_t>(ps.count), 0);
      for (int l : fl_s) ++count_s[static_cast<size_t>(l)];
      for (int l : fl_t) ++count_t[static_cast<size_t>(l)];
      // Parts too small on either side, or cuts whose two parts do not touch.
      std::vector<std::array<int, 2>> cut_parts = ps.cut_sides;
      const auto seam_s = cut_seams(source, gs, fl_s, cut_parts);
      const auto seam_t = cut_seams(target, gt, fl_t, cut_parts);
      for (size_t c = 0; c < cuts.size() && bad.empty(); ++c)
        if (seam_s[c].vertices.size() < 3 || seam_t[c].vertices.size() < 3) {
          log_warning("segment: cut " + str(static_cast<int>(c)) + " at source node " +
                      str(cuts[c].point.node) + ": the two parts do not meet on the " +
                      (seam_s[c].vertices.size() < 3 ? "source" : "target") + " mesh; dropped");
          bad.push_back(static_cast<int>(c));
        }
      for (int p = 0; p < ps.count && bad.empty(); ++p) {
        if (count_s[static_cast<size_t>(p)] >= o.min_part_faces &&
            count_t[static_cast<size_t>(p)] >= o.min_part_faces)
          continue;
        for (size_t c = 0; c < cuts.size(); ++c)
          if (cut_parts[c][0] == p || cut_parts[c][1] == p) {
            log_warning("segment: the part of source piece " + str(p) + " has " +
                        str(count_s[static_cast<size_t>(p)]) + " source and " +
                        str(count_t[static_cast<size_t>(p)]) +
                        " target faces; cut at source node " + str(cuts[c].point.node) +
                        " dropped");
            bad.push_back(static_cast<int>(c));
            break;
          }
      }
      if (bad.empty()) break;
    } else {
      for (int c : bad)
        log_warning("segment: the cut at source node " +
                    str(cuts[static_cast<size_t>(c)].point.node) +
                    " does not separate the target skeleton like the source one; dropped");
    }
    std::sort(bad.begin(), bad.end());
    for (auto it = bad.rbegin(); it != bad.rend(); ++it) {
      report.dropped_cuts.push_back(cuts[static_cast<size_t>(*it)].point.node);
      cuts.erase(cuts.begin() + *it);
    }
  }
  const int nparts = ps.count, ncuts = static_cast<int>(cuts.size());
  const std::vector<std::array<int, 2>> cut_parts = ps.cut_sides;

  phase("checks");
  // 4-5. Grow and refine every part on both meshes.
  const auto seam_s = cut_seams(source, gs, fl_s, cut_parts);
  const auto seam_t = cut_seams(target, gt, fl_t, cut_parts);
  GrowOptions go_s, go_t;
  go_s.min_rings = go_t.min_rings = o.overlap_min_rings;
  std::vector<Eigen::Vector3d> pts_s, pts_t;
  for (int c = 0; c < ncuts; ++c) {
    go_s.band_width.push_back(o.overlap * seam_s[static_cast<size_t>(c)].radius);
    go_t.band_width.push_back(o.overlap * seam_t[static_cast<size_t>(c)].radius);
    pts_s.push_back(cs[static_cast<size_t>(c)].point);
    pts_t.push_back(ct[static_cast<size_t>(c)].point);
  }
  std::vector<PartRegion> rs(static_cast<size_t>(nparts)), rt(static_cast<size_t>(nparts));
  for (int p = 0; p < nparts; ++p) {
    rs[static_cast<size_t>(p)] = grow_part(source, gs, fl_s, p, cut_parts, seam_s, pts_s, go_s);
    rt[static_cast<size_t>(p)] = grow_part(target, gt, fl_t, p, cut_parts, seam_t, pts_t, go_t);
    for (const PartRegion* r : {&rs[static_cast<size_t>(p)], &rt[static_cast<size_t>(p)]}) {
      report.band_triangles_removed += r->removed_triangles;
      report.fan_triangles_added += r->fan_triangles;
    }
  }

  phase("growing and refinement");
  // 6. Topology and the open loop.
  const double diag_s = std::max(bbox_diagonal(source), 1e-300);
  const double diag_t = std::max(bbox_diagonal(target), 1e-300);
  const double area_s = surface_area(source), area_t = surface_area(target);
  Segmentation seg;
  seg.source_vertices = source.num_vertices();
  seg.source_faces = source.num_faces();
  seg.target_vertices = target.num_vertices();
  seg.target_faces = target.num_faces();
  for (int p = 0; p < nparts; ++p) {
    Part part;
    part.id = p;
    const PartRegion& a = rs[static_cast<size_t>(p)];
    const PartRegion& b = rt[static_cast<size_t>(p)];
    const std::vector<int> nodes_s = piece_nodes(ps, p, nullptr);
    const std::vector<int> nodes_t = piece_nodes(pt, p, &t2s);
    for (int side = 0; side < 2; ++side) {
      const PartRegion& r = side == 0 ? a : b;
      const std::string name = side == 0 ? "source" : "target";
      const std::vector<int>& nodes = side == 0 ? nodes_s : nodes_t;
      std::string where = "part " + str(p) + " (" + name + " mesh, skeleton nodes";
      for (size_t i = 0; i < std::min<size_t>(nodes.size(), 3); ++i) where += " " + str(nodes[i]);
      where += nodes.size() > 3 ? " ...)" : ")";
      if (r.topology.components != 1)
        throw AlgorithmError(who + ": " + where + " has " + str(r.topology.components) +
                             " connected components after boundary refinement");
      if (r.topology.genus != 0)
        throw AlgorithmError(who + ": " + where + " has genus " + str(r.topology.genus) +
                             " (a handle): it cannot be embedded on a disk; the skeleton may miss "
                             "a cycle there");
      if (r.topology.boundaries < 1)
        throw AlgorithmError(who + ": " + where + " has no boundary loop");
      if (r.topology.nonmanifold_vertices > 0)
        throw AlgorithmError(who + ": " + where + " still touches itself at " +
                             str(r.topology.nonmanifold_vertices) +
                             " vertices after boundary refinement");
      if (!r.refine_converged)
        log_warning("segment: " + where + ": boundary refinement did not converge");
    }
    {
      // Diagnostic: a part's share of the surface should be similar on both meshes; a large
      // difference usually means the skeleton match paired different body regions.
      auto share = [](const Mesh& m, const std::vector<int>& faces) {
        double area = 0;
        for (int f : faces) {
          const Eigen::Vector3d p0 = m.V.row(m.F(f, 0)).transpose();
          const Eigen::Vector3d p1 = m.V.row(m.F(f, 1)).transpose();
          const Eigen::Vector3d p2 = m.V.row(m.F(f, 2)).transpose();
          area += 0.5 * (p1 - p0).cross(p2 - p0).norm();
        }
        return area;
      };
      const double fa = share(source, a.core_faces) / std::max(area_s, 1e-300);
      const double fb = share(target, b.core_faces) / std::max(area_t, 1e-300);
      if (std::max(fa, fb) > 3 * std::min(fa, fb))
        log_warning("segment: part " + str(p) + " covers " + std::to_string(100 * fa) +
                    "% of the source surface but " + std::to_string(100 * fb) +
                    "% of the target surface: check the skeleton match there");
    }
    // The open cut: present as a loop on both sides, longest loops.
    int open_cut = -1;
    double best = -1;
    for (int c = 0; c < ncuts; ++c) {
      const int la = loop_of_cut(a, c), lb = loop_of_cut(b, c);
      if (la < 0 || lb < 0) continue;
      const double score = a.loop_length[static_cast<size_t>(la)] / diag_s +
                           b.loop_length[static_cast<size_t>(lb)] / diag_t;
      if (score > best) {
        best = score;
        open_cut = c;
      }
    }
    int open_a, open_b;
    if (open_cut >= 0) {
      open_a = loop_of_cut(a, open_cut);
      open_b = loop_of_cut(b, open_cut);
    } else {
      // No cut has a loop on both sides: open the longest loop of each (both then bound the rest
      // of the mesh when the part has a single loop).
      open_a = static_cast<int>(std::max_element(a.loop_length.begin(), a.loop_length.end()) -
                                a.loop_length.begin());
      open_b = static_cast<int>(std::max_element(b.loop_length.begin(), b.loop_length.end()) -
                                b.loop_length.begin());
      log_warning("segment: part " + str(p) +
                  ": no cut has a boundary loop on both meshes; "
                  "opening the longest loop of each");
    }
    part.open_cut = open_cut;
    for (int side = 0; side < 2; ++side) {
      const PartRegion& r = side == 0 ? a : b;
      PartSide& ps_out = side == 0 ? part.source : part.target;
      ps_out.nodes = side == 0 ? nodes_s : nodes_t;
      ps_out.core_faces = r.core_faces;
      ps_out.faces = r.faces;
      const int open = side == 0 ? open_a : open_b;
      for (size_t li = 0; li < r.loops.size(); ++li) {
        PartBoundary pb;
        pb.vertices = r.loops[li];
        pb.cut = r.loop_cut[li];
        pb.open = static_cast<int>(li) == open;
        ps_out.boundaries.push_back(std::move(pb));
      }
    }

    // 7. Automatic matching points on the open loops.
    const std::vector<int>& loop_a = a.loops[static_cast<size_t>(open_a)];
    const std::vector<int>& loop_b = b.loops[static_cast<size_t>(open_b)];
    const Eigen::Vector3d ca = a.loop_centroid[static_cast<size_t>(open_a)];
    const Eigen::Vector3d cb = b.loop_centroid[static_cast<size_t>(open_b)];
    const int rc = open_cut >= 0 ? open_cut
                                 : (a.loop_cut[static_cast<size_t>(open_a)] >= 0
                                        ? a.loop_cut[static_cast<size_t>(open_a)]
                                        : 0);
    const CutPoint& cut_s = cs[static_cast<size_t>(rc)];
    const CutPoint& cut_t = ct[static_cast<size_t>(rc)];
    std::vector<std::pair<int, int>> candidates;
    for (const auto& [g, h] : partner)
      if (fs.degree[static_cast<size_t>(g)] > 0 && fs.degree[static_cast<size_t>(g)] != 2 &&
          h >= 0 && h < static_cast<int>(ts.nodes.size()))
        candidates.push_back({g, h});
    const std::vector<int> excluded = {cuts[static_cast<size_t>(rc)].ends[0],
                                       cuts[static_cast<size_t>(rc)].ends[1]};
    ReferenceDirection ref = reference_direction(ss, ts, cut_s, cut_t, candidates, excluded, 0.5);
    if (ref.feature < 0) {
      std::vector<std::pair<int, int>> all;
      for (const auto& [g, h] : partner)
        if (h >= 0 && h < static_cast<int>(ts.nodes.size())) all.push_back({g, h});
      ref = reference_direction(ss, ts, cut_s, cut_t, all, {}, 0.5);
    }
    Eigen::Vector3d dir_a, dir_b;
    if (ref.feature >= 0) {
      dir_a = ref.source;
      dir_b = ref.target;
      log_verbose("segment: part " + str(p) + ": matching-point reference toward source feature " +
                  str(ref.feature));
    } else {
      // No usable feature: the loop vertex farthest from the loop centre on each side.
      auto farthest = [&](const Mesh& m, const std::vector<int>& loop, const Eigen::Vector3d& c,
                          const Eigen::Vector3d& n) {
        Eigen::Vector3d best_d = Eigen::Vector3d::Zero();
        double bl = -1;
        for (int v : loop) {
          Eigen::Vector3d d = Eigen::Vector3d(m.V.row(v).transpose()) - c;
          d -= d.dot(n) * n;
          if (d.norm() > bl + 1e-12) {
            bl = d.norm();
            best_d = d;
          }
        }
        return best_d;
      };
      dir_a = farthest(source, loop_a, ca, cut_s.tangent);
      dir_b = farthest(target, loop_b, cb, cut_t.tangent);
      log_warning("segment: part " + str(p) +
                  ": no matched feature gives a reference direction; matching point at the "
                  "loop's farthest vertex");
    }
    for (int k = 0; k < o.matching_points; ++k) {
      const double sign = k == 0 ? 1.0 : -1.0;
      MatchingPoint mp;
      mp.source_vertex = loop_vertex_toward(source, loop_a, ca, cut_s.tangent, sign * dir_a);
      mp.target_vertex = loop_vertex_toward(target, loop_b, cb, cut_t.tangent, sign * dir_b);
      mp.origin = "auto";
      mp.cut = open_cut;
      bool dup = false;
      for (const auto& q : part.matching_points)
        dup = dup || q.source_vertex == mp.source_vertex || q.target_vertex == mp.target_vertex;
      if (!dup && mp.source_vertex >= 0 && mp.target_vertex >= 0)
        part.matching_points.push_back(mp);
    }
    seg.parts.push_back(std::move(part));
  }

  // User matching points replace the automatic ones of the parts they name.
  if (user) {
    std::map<int, std::vector<MatchingPoint>> by_part;
    for (size_t i = 0; i < user->points.size(); ++i) {
      const UserMatchingPoint& u = user->points[i];
      const std::string where = "points[" + std::to_string(i) + "]";
      if (u.part >= nparts)
        throw InvalidInputError(
            user->path, where + ": part " + str(u.part) + " out of range 0.." + str(nparts - 1));
      const Part& part = seg.parts[static_cast<size_t>(u.part)];
      auto open_loop = [](const PartSide& s) -> const std::vector<int>& {
        for (const auto& b : s.boundaries)
          if (b.open) return b.vertices;
        return s.boundaries.front().vertices;
      };
      MatchingPoint mp;
      mp.origin = "user";
      mp.cut = part.open_cut;
      for (int side = 0; side < 2; ++side) {
        const Mesh& m = side == 0 ? source : target;
        const int vid = side == 0 ? u.source_vertex : u.target_vertex;
        const bool has_point = side == 0 ? u.has_source_point : u.has_target_point;
        Eigen::Vector3d x = side == 0 ? u.source_point : u.target_point;
        if (!has_point) {
          if (vid < 0 || vid >= m.num_vertices())
            throw InvalidInputError(user->path, where + ": " + (side == 0 ? "source" : "target") +
                                                    "_vertex " + str(vid) + " out of range 0.." +
                                                    str(m.num_vertices() - 1));
          x = m.V.row(vid).transpose();
        }
        const int snapped =
            nearest_loop_vertex(m, open_loop(side == 0 ? part.source : part.target), x);
        (side == 0 ? mp.source_vertex : mp.target_vertex) = snapped;
        if (!has_point && snapped != vid)
          log_info("segment: " + user->path + " " + where + ": " +
                   (side == 0 ? "source" : "target") + " vertex " + str(vid) +
                   " snapped to open-loop vertex " + str(snapped));
      }
      by_part[u.part].push_back(mp);
      if (by_part[u.part].size() > 2)
        throw InvalidInputError(user->path,
                                "part " + str(u.part) + " has more than two matching points");
    }
    for (auto& [p, mps] : by_part) seg.parts[static_cast<size_t>(p)].matching_points = mps;
  }

  for (int c = 0; c < ncuts; ++c) {
    SkeletonCut sc;
    sc.id = c;
    sc.source_node = cs[static_cast<size_t>(c)].node;
    sc.target_node = ct[static_cast<size_t>(c)].node;
    sc.parts = cut_parts[static_cast<size_t>(c)];
    sc.source_branch = cs[static_cast<size_t>(c)].branch;
    sc.source_t = cs[static_cast<size_t>(c)].t;
    sc.target_branch = ct[static_cast<size_t>(c)].branch;
    sc.target_t = ct[static_cast<size_t>(c)].t;
    seg.cuts.push_back(sc);
  }
  phase("loops and matching points");
  log_info("segment: " + str(nparts) + " parts, " + str(ncuts) + " cuts (" +
           str(static_cast<int>(fs.removed_tips.size())) + " terminal paths filtered, " +
           str(static_cast<int>(report.dropped_cuts.size())) + " cuts dropped)");
  if (report_out) *report_out = report;
  return seg;
}

Eigen::MatrixXd part_vertex_colors(const Segmentation& seg, const Mesh& mesh, bool source_side) {
  const int nv = mesh.num_vertices();
  std::vector<std::vector<int>> parts_of(static_cast<size_t>(nv));
  for (const Part& p : seg.parts) {
    const PartSide& s = source_side ? p.source : p.target;
    for (int f : s.faces) {
      if (f < 0 || f >= mesh.num_faces()) continue;
      for (int k = 0; k < 3; ++k) parts_of[static_cast<size_t>(mesh.F(f, k))].push_back(p.id);
    }
  }
  Eigen::MatrixXd colors(nv, 3);
  for (int v = 0; v < nv; ++v) {
    auto& ps = parts_of[static_cast<size_t>(v)];
    std::sort(ps.begin(), ps.end());
    ps.erase(std::unique(ps.begin(), ps.end()), ps.end());
    Eigen::Vector3d c = categorical_color(-1);
    if (!ps.empty()) {
      c.setZero();
      for (int p : ps) c += categorical_color(p);
      c /= static_cast<double>(ps.size());
      if (ps.size() > 1) c = 0.55 * c + 0.45 * Eigen::Vector3d::Ones();  // overlap: blend, lighter
    }
    colors.row(v) = c.transpose();
  }
  return colors;
}

}  // namespace xparam
