#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "common/aabb_tree.h"
#include "common/errors.h"
#include "common/json_io.h"
#include "common/load_mesh.h"
#include "common/log.h"
#include "common/map_io.h"
#include "common/mesh_io.h"
#include "stages/evaluate/evaluate.h"
#include "stages/evaluate/ground_truth.h"
#include "stages/report/report.h"
#include "test_support.h"

using namespace xparam;
using xparam::testing::icosphere;
using xparam::testing::run_command;
using xparam::testing::shared_data;
using xparam::testing::stage_binary;
using xparam::testing::temp_dir;
using xparam::testing::write_text;

namespace {


SurfaceMap identity_map(const Mesh& source, const Mesh& target) {
  return identity_surface_map(source.num_vertices(), source.num_vertices(), target);
}

// Map sending every source vertex to the closest target point of f(vertex position).
template <typename Fn>
SurfaceMap projected_map(const Mesh& source, const Mesh& target, const Fn& f) {
  const AabbTree tree(target);
  SurfaceMap m;
  for (int i = 0; i < source.num_vertices(); ++i) {
    const ClosestPoint cp = tree.closest_point(f(Eigen::Vector3d(source.V.row(i).transpose())));
    m.target_face.push_back(cp.face);
    m.bary.push_back(cp.bary);
    m.position.push_back(cp.point);
  }
  return m;
}

const json& gt_block(const EvaluateResult& r) { return r.metrics.at("ground_truth"); }

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool have_binary() { return std::filesystem::exists(stage_binary("evaluate")); }

}  // namespace

TEST(Evaluate, SphereGroundTruthAgainstItselfScoresZero) {
  const Mesh s = icosphere(3);
  const SurfaceMap map = identity_map(s, s);
  const GroundTruth gt = ground_truth_from_map(map, "map");
  EvaluateOptions opt;
  opt.samples = 0;
  const EvaluateResult r = run_evaluate(opt, s, s, map, &gt, nullptr);
  const json& m = r.metrics;
  EXPECT_EQ(m["coverage"].get<double>(), 1.0) << "coverage of the identity map";
  EXPECT_EQ(m["flipped_count"].get<int>(), 0) << "flips of the identity map";
  EXPECT_TRUE(m["flipped_faces"].empty()) << "no flipped face listed for the identity map";
  EXPECT_EQ(m["degenerate_count"].get<int>(), 0) << "degenerate images of the identity map";
  EXPECT_EQ(gt_block(r)["max"].get<double>(), 0.0) << "ground truth against itself";
  EXPECT_EQ(gt_block(r)["evaluated"].get<int>(), s.num_vertices()) << "every vertex evaluated";
  EXPECT_EQ(gt_block(r)["skipped"].get<int>(), 0) << "nothing skipped";
  EXPECT_EQ(gt_block(r)["curve"][0][1].get<double>(), 1.0) << "curve at threshold 0";
  EXPECT_EQ(gt_block(r)["curve"].size(), 26u) << "thresholds 0, 0.01, ..., 0.25";
  // Distortion of the identity: sigma1 = sigma2 = 1.
  const json& d = m["distortion"];
  for (const char* key : {"mean", "median", "p95", "max", "area_weighted_mean"}) {
    EXPECT_NEAR(d["l2_stretch"][key].get<double>(), 1.0, 1e-9) << "L2 stretch " << key;
    EXPECT_NEAR(d["conformal"][key].get<double>(), 1.0, 1e-9) << "conformal " << key;
    EXPECT_NEAR(d["area"][key].get<double>(), 1.0, 1e-9) << "area distortion " << key;
    EXPECT_NEAR(d["symmetric_dirichlet"][key].get<double>(), 4.0, 1e-8)
        << "symmetric Dirichlet " << key;
  }
  for (int f = 0; f < s.num_faces(); ++f) {
    ASSERT_NEAR(r.sigma1[static_cast<size_t>(f)], 1.0, 1e-9) << "sigma1 of face " << f;
    ASSERT_NEAR(r.sigma2[static_cast<size_t>(f)], 1.0, 1e-9) << "sigma2 of face " << f;
  }
}

TEST(Evaluate, RigidRotatedScaledCopyHasNoDistortionAndNoError) {
  const Mesh s = icosphere(3);
  Mesh t = s;
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())).toRotationMatrix();
  for (int i = 0; i < t.num_vertices(); ++i)
    t.V.row(i) = (2.5 * R * s.V.row(i).transpose() + Eigen::Vector3d(3, -1, 2)).transpose();
  const SurfaceMap map = identity_map(s, t);
  const GroundTruth gt = ground_truth_from_map(identity_map(s, t), "identity");
  EvaluateOptions opt;
  opt.samples = 0;
  const EvaluateResult r = run_evaluate(opt, s, t, map, &gt, nullptr);
  const json& d = r.metrics["distortion"];
  EXPECT_NEAR(d["scale"].get<double>(), 2.5, 1e-9) << "scale normalisation sqrt(area ratio)";
  EXPECT_NEAR(d["l2_stretch"]["max"].get<double>(), 1.0, 1e-9) << "L2 stretch of a similarity";
  EXPECT_NEAR(d["l2_stretch"]["mean"].get<double>(), 1.0, 1e-9) << "L2 stretch mean";
  EXPECT_NEAR(d["conformal"]["max"].get<double>(), 1.0, 1e-9) << "conformal distortion";
  EXPECT_NEAR(d["area"]["max"].get<double>(), 1.0, 1e-9) << "area distortion";
  EXPECT_EQ(r.metrics["flipped_count"].get<int>(), 0) << "no flips under a rotation";
  EXPECT_EQ(gt_block(r)["max"].get<double>(), 0.0) << "error of the exact map";
}

TEST(Evaluate, EverythingToOneVertexHasLargeError) {
  const Mesh s = icosphere(3);
  SurfaceMap map = identity_map(s, s);
  for (int i = 0; i < map.size(); ++i) {
    map.target_face[static_cast<size_t>(i)] = 0;
    map.bary[static_cast<size_t>(i)] = Eigen::Vector3d(1, 0, 0);
    map.position[static_cast<size_t>(i)] = s.V.row(s.F(0, 0)).transpose();
  }
  const GroundTruth gt = ground_truth_from_map(identity_map(s, s), "identity");
  EvaluateOptions opt;
  opt.samples = 0;
  const EvaluateResult r = run_evaluate(opt, s, s, map, &gt, nullptr);
  // Mean great-circle distance to a fixed point is pi/2 on the unit sphere: / sqrt(4 pi) = 0.443.
  EXPECT_NEAR(gt_block(r)["mean"].get<double>(), 0.443, 0.02) << "mean error of the constant map";
  EXPECT_GT(gt_block(r)["max"].get<double>(), 0.85) << "max error (antipode: pi / sqrt(4 pi))";
  EXPECT_EQ(gt_block(r)["geodesic"]["heat_solves"].get<int>(), 1)
      << "all far pairs share one end point: one heat solve";
  EXPECT_EQ(r.metrics["degenerate_count"].get<int>(), s.num_faces()) << "every image degenerate";
  EXPECT_TRUE(r.metrics["distortion"]["l2_stretch"]["mean"].is_null()) << "no distortion values";
}

TEST(Evaluate, MirroredMapOfSymmetricShapeIsWrongFarFromThePlane) {
  const Mesh s = icosphere(3);
  const SurfaceMap map = projected_map(s, s, [](Eigen::Vector3d p) {
    p.x() = -p.x();
    return p;
  });
  const GroundTruth gt = ground_truth_from_map(identity_map(s, s), "identity");
  EvaluateOptions opt;
  opt.samples = 0;
  const EvaluateResult r = run_evaluate(opt, s, s, map, &gt, nullptr);
  ASSERT_EQ(r.errors.size(), static_cast<size_t>(s.num_vertices())) << "every vertex evaluated";
  int far = 0;
  for (size_t k = 0; k < r.errors.size(); ++k) {
    const int v = gt.source_vertex[static_cast<size_t>(r.evaluated[k])];
    if (std::abs(s.V(v, 0)) > 0.3) {
      ++far;
      EXPECT_GT(r.errors[k], 0.1) << "vertex " << v << " at x = " << s.V(v, 0);
    }
  }
  EXPECT_GT(far, 200) << "enough vertices far from the plane";
  EXPECT_GT(r.metrics["flipped_fraction"].get<double>(), 0.95)
      << "a reflection flips every triangle";
  // flipped_faces: the ids of the flagged faces, in order, at most 1000 of them.
  const std::vector<int> listed = r.metrics["flipped_faces"].get<std::vector<int>>();
  std::vector<int> flagged;
  for (size_t f = 0; f < r.flipped.size(); ++f)
    if (r.flipped[f] && flagged.size() < 1000) flagged.push_back(static_cast<int>(f));
  EXPECT_EQ(listed, flagged) << "flipped_faces lists the first flipped faces";
  EXPECT_EQ(static_cast<int>(listed.size()), std::min(1000, r.metrics["flipped_count"].get<int>()))
      << "flipped_faces: min(1000, flipped_count) ids";
  EXPECT_EQ(r.metrics["coverage"].get<double>(), 1.0) << "projected images lie on the surface";
  // Euclidean variant: chord <= arc.
  opt.euclidean = true;
  const EvaluateResult e = run_evaluate(opt, s, s, map, &gt, nullptr);
  EXPECT_LT(gt_block(e)["mean"].get<double>(), gt_block(r)["mean"].get<double>())
      << "Euclidean errors are below geodesic ones";
  EXPECT_EQ(gt_block(e)["distance"].get<std::string>(), "euclidean") << "distance kind reported";
}

TEST(Evaluate, SamplingIsSeededAndDeterministic) {
  const Mesh s = icosphere(3);
  const SurfaceMap map =
      projected_map(s, s, [](Eigen::Vector3d p) { return Eigen::Vector3d(p.y(), -p.x(), p.z()); });
  const GroundTruth gt = ground_truth_from_map(identity_map(s, s), "identity");
  EvaluateOptions opt;
  opt.samples = 100;
  const EvaluateResult a = run_evaluate(opt, s, s, map, &gt, nullptr);
  const EvaluateResult b = run_evaluate(opt, s, s, map, &gt, nullptr);
  EXPECT_EQ(a.evaluated.size(), 100u) << "--samples 100 evaluates 100 pairs";
  EXPECT_EQ(a.metrics.dump(), b.metrics.dump()) << "same inputs, same metrics";
  opt.seed = 2;
  const EvaluateResult c = run_evaluate(opt, s, s, map, &gt, nullptr);
  EXPECT_NE(a.evaluated, c.evaluated) << "another seed picks other vertices";
  opt.threads = 1;
  opt.seed = 1;
  const EvaluateResult d = run_evaluate(opt, s, s, map, &gt, nullptr);
  EXPECT_EQ(a.metrics.dump(), d.metrics.dump()) << "metrics depend on the thread count";
}

TEST(Evaluate, SeamContinuity) {
  const Mesh s = icosphere(4);
  std::vector<int> part(static_cast<size_t>(s.num_faces()));
  std::vector<int> seen(static_cast<size_t>(s.num_vertices()), 0);
  for (int f = 0; f < s.num_faces(); ++f) {
    const double z = (s.V(s.F(f, 0), 2) + s.V(s.F(f, 1), 2) + s.V(s.F(f, 2), 2)) / 3;
    part[static_cast<size_t>(f)] = z > 0 ? 1 : 0;
    for (int k = 0; k < 3; ++k)
      seen[static_cast<size_t>(s.F(f, k))] |= 1 << part[static_cast<size_t>(f)];
  }
  EvaluateOptions opt;
  const EvaluateResult id = run_evaluate(opt, s, s, identity_map(s, s), nullptr, &part);
  EXPECT_NEAR(id.metrics["seams"]["ratio"].get<double>(), 1.0, 1e-9)
      << "identity: seam edges stretch like interior edges";
  EXPECT_GT(id.metrics["seams"]["boundary_edges"].get<int>(), 30) << "seam edges found";
  // Seam vertices (in both parts) pushed along the seam, alternately forwards and backwards:
  // seam edges stretch about twice as much as the interior edges touching the seam.
  std::vector<std::pair<double, int>> seam;
  for (int v = 0; v < s.num_vertices(); ++v)
    if (seen[static_cast<size_t>(v)] == 3) seam.push_back({std::atan2(s.V(v, 1), s.V(v, 0)), v});
  std::sort(seam.begin(), seam.end());
  std::vector<double> turn(static_cast<size_t>(s.num_vertices()), 0.0);
  for (size_t k = 0; k < seam.size(); ++k)
    turn[static_cast<size_t>(seam[k].second)] = k % 2 ? 0.03 : -0.03;
  int next = 0;
  const SurfaceMap torn = projected_map(s, s, [&](Eigen::Vector3d p) {
    const double a = turn[static_cast<size_t>(next++)];
    return Eigen::Vector3d(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()) * p);
  });
  const EvaluateResult t = run_evaluate(opt, s, s, torn, nullptr, &part);
  EXPECT_GT(t.metrics["seams"]["ratio"].get<double>(), 1.2)
      << "stretched seam: " << t.metrics["seams"].dump();
}

TEST(Evaluate, MapJsonRoundTripAndValidation) {
  const Mesh s = icosphere(2);
  const SurfaceMap map = identity_map(s, s);
  const json doc = surface_map_to_json(map, s.num_faces(), json::object());
  EXPECT_EQ(doc["schema"], "xparam.map/1") << "schema tag";
  const SurfaceMap back = surface_map_from_json(doc, "m.json", s.num_vertices(), s);
  EXPECT_EQ(back.target_face, map.target_face) << "faces survive the round trip";
  // Position alone: projected.
  json pos_only = doc;
  pos_only.erase("target_face");
  pos_only.erase("bary");
  const SurfaceMap proj = surface_map_from_json(pos_only, "m.json", s.num_vertices(), s);
  for (int i = 0; i < s.num_vertices(); ++i)
    ASSERT_LT((surface_point_position(s, proj.target_face[static_cast<size_t>(i)],
                                      proj.bary[static_cast<size_t>(i)]) -
               s.V.row(i).transpose())
                  .norm(),
              1e-12)
        << "projected position of vertex " << i;
  auto expect_bad = [&](json d, int n, const std::string& needle) {
    try {
      surface_map_from_json(d, "m.json", n, s);
      ADD_FAILURE() << "accepted a bad map (expected '" << needle << "')";
    } catch (const InvalidInputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("m.json"), std::string::npos) << "names the file";
    }
  };
  expect_bad(doc, s.num_vertices() + 1, "source mesh");
  json d1 = doc;
  d1.erase("source_vertices");
  d1["target_face"].erase(d1["target_face"].begin());
  expect_bad(d1, s.num_vertices(), "entries");
  json d2 = doc;
  d2["target_face"][5] = s.num_faces();
  expect_bad(d2, s.num_vertices(), "out of range");
  json d3 = doc;
  d3["bary"][3] = {0.5, 0.2, 0.2};
  expect_bad(d3, s.num_vertices(), "sums to");
  json d4 = doc;
  d4["bary"][3] = {0.5, "x", 0.5};
  expect_bad(d4, s.num_vertices(), "3 numbers");
}

TEST(Evaluate, MapJsonBaryIsInTheTargetFilesCornerOrder) {
  // Face 7 of the target file is wound against its neighbours; load_mesh reverses it. map.json
  // must give bary for the file's corners (the public interface), so a reader that
  // takes the target file as it is finds the same point, and reading it back restores the map.
  const std::string dir = temp_dir("eval-map-corners");
  const Mesh s = icosphere(1);
  Mesh file = s;
  std::swap(file.F(7, 1), file.F(7, 2));
  write_mesh(dir + "/t.off", file);
  const LoadedMesh tgt = load_mesh(dir + "/t.off");
  ASSERT_EQ(tgt.report.reoriented_faces, 1) << "test set-up: one face re-oriented";
  ASSERT_EQ(tgt.reversed_faces.size(), static_cast<size_t>(tgt.mesh.num_faces()))
      << "reversed_faces: one flag per face";
  EXPECT_EQ(tgt.reversed_faces[7], 1) << "face 7 is flagged";
  EXPECT_EQ(std::count(tgt.reversed_faces.begin(), tgt.reversed_faces.end(), 1), 1)
      << "only face 7 is flagged";
  SurfaceMap map = identity_map(s, tgt.mesh);
  map.target_face[0] = 7;
  map.bary[0] = Eigen::Vector3d(0.1, 0.3, 0.6);
  map.position[0] = surface_point_position(tgt.mesh, 7, map.bary[0]);
  const json doc = surface_map_to_json(map, tgt, json::object());
  Eigen::Vector3d from_file = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k)
    from_file +=
        doc["bary"][0][static_cast<size_t>(k)].get<double>() * file.V.row(file.F(7, k)).transpose();
  EXPECT_LT((from_file - map.position[0]).norm(), 1e-12)
      << "bary with the file's corners gives the position";
  const SurfaceMap back = surface_map_from_json(doc, "m.json", s.num_vertices(), tgt);
  EXPECT_LT((back.bary[0] - map.bary[0]).norm(), 1e-15) << "read back in the repaired order";
  EXPECT_LT((back.position[0] - map.position[0]).norm(), 1e-12) << "position read back";
  EXPECT_EQ(back.bary[1], map.bary[1]) << "a face that was not reversed is unchanged";
}

TEST(Evaluate, BeCoSFacePermutationForReorientedFaces) {
  // A sphere whose face 7 is stored with reversed winding: load_mesh re-orients it, and the
  // BeCoS reader must permute the file-order weights to the repaired corner order.
  const std::string dir = temp_dir("eval-becos");
  Mesh s = icosphere(1);
  Mesh flipped = s;
  std::swap(flipped.F(7, 1), flipped.F(7, 2));
  write_mesh(dir + "/s.off", s);
  write_mesh(dir + "/t.off", flipped);
  const LoadedMesh src = load_mesh(dir + "/s.off"), tgt = load_mesh(dir + "/t.off");
  ASSERT_EQ(tgt.report.reoriented_faces, 1) << "test set-up: one face re-oriented";
  std::string text;
  const Eigen::Vector3d w(0.1, 0.3, 0.6);
  Eigen::Vector3d expect = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) expect += w[k] * s.V.row(flipped.F(7, k)).transpose();
  for (int i = 0; i < s.num_vertices(); ++i) text += i == 0 ? "7 0.1 0.3 0.6\n" : "-1 0 0 0\n";
  write_text(dir, "gt.txt", text);
  const GroundTruth gt = read_ground_truth(dir + "/gt.txt", src, tgt);
  ASSERT_EQ(gt.size(), 1) << "one pair";
  EXPECT_EQ(gt.skipped, s.num_vertices() - 1) << "-1 lines are skipped";
  const Eigen::Vector3d got =
      surface_point_position(tgt.mesh, gt.target[0].face, gt.target[0].bary);
  EXPECT_LT((got - expect).norm(), 1e-12) << "weights follow the file's corner order";
}

TEST(Evaluate, ToscaWolfIdentityScoresZero) {
  const std::string w0 = shared_data("tosca/wolf0.off"), w1 = shared_data("tosca/wolf1.off");
  if (w0.empty() || w1.empty()) GTEST_SKIP() << "shared data tosca/wolf*.off not present";
  const LoadedMesh s = load_mesh(w0), t = load_mesh(w1);
  const std::string dir = temp_dir("eval-wolf");
  const SurfaceMap map = identity_surface_map(s.mesh.num_vertices(), s.original_vertices(), t.mesh);
  write_json_document(dir + "/map.json",
                      surface_map_to_json(map, t.mesh.num_faces(), json::object()));
  const GroundTruth gt = read_ground_truth("identity", s, t);
  EXPECT_EQ(gt.size(), 4344) << "identity pairs for wolf0";
  EvaluateOptions opt;
  opt.samples = 0;
  const EvaluateResult r =
      run_evaluate(opt, s.mesh, t.mesh,
                   surface_map_from_json(read_json_document(dir + "/map.json", "map", 1),
                                         dir + "/map.json", s.mesh.num_vertices(), t.mesh),
                   &gt, nullptr);
  EXPECT_EQ(r.metrics["coverage"].get<double>(), 1.0) << "coverage";
  EXPECT_EQ(r.metrics["flipped_count"].get<int>(), 0) << "identity between poses: no flips";
  EXPECT_EQ(gt_block(r)["max"].get<double>(), 0.0) << "identity against identity ground truth";
  if (!have_binary()) GTEST_SKIP() << "xparam-evaluate not built";
  std::string out;
  const std::string cmd = stage_binary("evaluate") + " -q --source-mesh " + w0 + " --target-mesh " +
                          w1 + " --map " + dir + "/map.json --ground-truth identity --out " + dir +
                          "/metrics.json";
  ASSERT_EQ(run_command(cmd, &out), 0) << out;
  const json m = read_json_document(dir + "/metrics.json", "metrics", 1);
  EXPECT_EQ(m["ground_truth"]["mean"].get<double>(), 0.0) << "CLI: error 0";
  EXPECT_EQ(m["coverage"].get<double>(), 1.0) << "CLI: coverage 1";
  EXPECT_EQ(m["flipped_fraction"].get<double>(), 0.0) << "CLI: no flips";
  EXPECT_FALSE(provenance_input_hash(m, "map").empty()) << "CLI: map hash in provenance";
  // Byte-identical rerun.
  ASSERT_EQ(run_command(cmd + "2", &out), 0) << out;
  EXPECT_EQ(slurp(dir + "/metrics.json"), slurp(dir + "/metrics.json2")) << "rerun differs";
}

TEST(Evaluate, BeCoSReaderOnWolfToDog) {
  const std::string w0 = shared_data("tosca/wolf0.off"), d0 = shared_data("tosca/dog0.off");
  const std::string corr = shared_data("tosca/corr/tosca_wolf0_tosca_dog0_corres.txt");
  if (w0.empty() || d0.empty() || corr.empty()) GTEST_SKIP() << "shared BeCoS data not present";
  const LoadedMesh s = load_mesh(w0), t = load_mesh(d0);
  const GroundTruth gt = read_ground_truth(corr, s, t);
  EXPECT_EQ(gt.format, "becos") << "format detected";
  EXPECT_EQ(gt.size() + gt.skipped, 4344) << "one line per wolf0 vertex";
  for (int k = 0; k < gt.size(); ++k) {
    ASSERT_GE(gt.target[static_cast<size_t>(k)].face, 0) << "pair " << k;
    ASSERT_LT(gt.target[static_cast<size_t>(k)].face, t.report.file_faces) << "pair " << k;
    ASSERT_NEAR(gt.target[static_cast<size_t>(k)].bary.sum(), 1.0, 1e-12) << "pair " << k;
  }
  // The ground truth as a map scores 0 against itself.
  SurfaceMap map = identity_surface_map(s.mesh.num_vertices(), 0, t.mesh);
  for (int k = 0; k < gt.size(); ++k) {
    const size_t v = static_cast<size_t>(gt.source_vertex[static_cast<size_t>(k)]);
    map.target_face[v] = gt.target[static_cast<size_t>(k)].face;
    map.bary[v] = gt.target[static_cast<size_t>(k)].bary;
    map.position[v] = surface_point_position(t.mesh, map.target_face[v], map.bary[v]);
  }
  EvaluateOptions opt;
  const EvaluateResult r = run_evaluate(opt, s.mesh, t.mesh, map, &gt, nullptr);
  EXPECT_EQ(gt_block(r)["max"].get<double>(), 0.0) << "BeCoS ground truth against itself";
  // Wrong line count.
  const std::string dir = temp_dir("eval-becos-bad");
  std::string text = slurp(corr);
  text.erase(text.rfind('\n', text.size() - 2) + 1);  // drop the last line
  write_text(dir, "short.txt", text);
  try {
    read_ground_truth(dir + "/short.txt", s, t);
    ADD_FAILURE() << "accepted a ground truth with 4343 lines";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("4343"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("short.txt"), std::string::npos) << e.what();
  }
}

TEST(Evaluate, VtsReaderOnTosca5k) {
  const std::string c0 = shared_data("tosca_5k/cat0.off"), c1 = shared_data("tosca_5k/cat1.off");
  const std::string v0 = shared_data("tosca_5k/corres/cat0.vts");
  const std::string v1 = shared_data("tosca_5k/corres/cat1.vts");
  if (c0.empty() || c1.empty() || v0.empty() || v1.empty()) GTEST_SKIP() << "tosca_5k not present";
  const LoadedMesh s = load_mesh(c0), t = load_mesh(c1);
  const GroundTruth gt = read_ground_truth(v0 + "," + v1, s, t);
  EXPECT_EQ(gt.format, "vts") << "format detected";
  EXPECT_EQ(gt.size(), 5000) << "one pair per line";
  EXPECT_EQ(gt.skipped, 0) << "nothing skipped";
  for (int k = 0; k < gt.size(); ++k) {
    ASSERT_LT(gt.source_vertex[static_cast<size_t>(k)], s.original_vertices()) << "pair " << k;
    ASSERT_GE(gt.source_vertex[static_cast<size_t>(k)], 0) << "pair " << k;
  }
  // The map built from the lists themselves scores 0 on the listed vertices (first line wins
  // for a repeated source vertex, so only check consistent ones).
  SurfaceMap map = identity_surface_map(s.mesh.num_vertices(), 0, t.mesh);
  std::vector<int> tv(static_cast<size_t>(s.mesh.num_vertices()), 0);
  for (int k = gt.size() - 1; k >= 0; --k) {
    const size_t v = static_cast<size_t>(gt.source_vertex[static_cast<size_t>(k)]);
    map.target_face[v] = gt.target[static_cast<size_t>(k)].face;
    map.bary[v] = gt.target[static_cast<size_t>(k)].bary;
  }
  for (int i = 0; i < map.size(); ++i)
    if (map.target_face[static_cast<size_t>(i)] < 0) {
      map.target_face[static_cast<size_t>(i)] = 0;
      map.bary[static_cast<size_t>(i)] = Eigen::Vector3d(1, 0, 0);
    }
  for (int i = 0; i < map.size(); ++i)
    map.position[static_cast<size_t>(i)] = surface_point_position(
        t.mesh, map.target_face[static_cast<size_t>(i)], map.bary[static_cast<size_t>(i)]);
  EvaluateOptions opt;
  const EvaluateResult r = run_evaluate(opt, s.mesh, t.mesh, map, &gt, nullptr);
  EXPECT_GT(gt_block(r)["curve"][0][1].get<double>(), 0.5)
      << "most listed pairs agree with the map built from them";
  // Unequal line counts.
  const std::string dir = temp_dir("eval-vts");
  write_text(dir, "a.vts", "1\n2\n3\n");
  write_text(dir, "b.vts", "1\n2\n");
  EXPECT_THROW(read_ground_truth(dir + "/a.vts," + dir + "/b.vts", s, t), InvalidInputError)
      << "line counts differ";
  write_text(dir, "c.vts", "0\n1\n");
  EXPECT_THROW(read_ground_truth(dir + "/c.vts," + dir + "/b.vts", s, t), InvalidInputError)
      << ".vts ids are 1-based: 0 is out of range";
}

// Per-vertex errors (EvaluateOptions::vertex_errors, xparam-evaluate --errors-out): every
// vertex with a ground-truth pair gets a value whatever --samples is, in source vertex order,
// the metrics are unchanged, and the text is what xparam-report --ground-truth-errors reads.
TEST(Evaluate, PerVertexErrorsGroundTruthAgainstItselfAreAllZero) {
  const Mesh s = icosphere(3);
  const SurfaceMap map = identity_map(s, s);
  const GroundTruth gt = ground_truth_from_map(map, "map");
  EvaluateOptions opt;
  opt.samples = 50;
  const EvaluateResult plain = run_evaluate(opt, s, s, map, &gt, nullptr);
  opt.vertex_errors = true;
  for (const bool geodesic : {false, true}) {
    opt.vertex_errors_geodesic = geodesic;
    const std::string kind = geodesic ? "geodesic" : "Euclidean";
    const EvaluateResult r = run_evaluate(opt, s, s, map, &gt, nullptr);
    ASSERT_EQ(r.vertex_errors.size(), static_cast<size_t>(s.num_vertices()))
        << kind << " per-vertex errors: not one value per source vertex";
    EXPECT_EQ(r.vertex_errors_count, s.num_vertices())
        << kind << " per-vertex errors: not every vertex with ground truth has a value "
        << "(samples = 50)";
    for (int v = 0; v < s.num_vertices(); ++v)
      ASSERT_EQ(r.vertex_errors[static_cast<size_t>(v)], 0.0)
          << kind << " per-vertex error of the ground truth against itself is not 0 at vertex "
          << v;
    EXPECT_EQ(r.metrics.dump(), plain.metrics.dump())
        << "asking for per-vertex errors changed the metrics (metrics.json must not depend on it)";
    EXPECT_EQ(r.evaluated.size(), 50u) << "the metrics' sample size changed";
  }
}

TEST(Evaluate, PerVertexErrorsOfARotatedMapArePositiveAndInVertexOrder) {
  const Mesh s = icosphere(3);
  const double angle = 0.25;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const SurfaceMap map =
      projected_map(s, s, [&](Eigen::Vector3d p) { return Eigen::Vector3d(R * p); });
  // Ground truth on every other vertex only: the rest must be NaN.
  GroundTruth gt = ground_truth_from_map(identity_map(s, s), "identity");
  GroundTruth half;
  half.format = gt.format;
  for (int k = 0; k < gt.size(); ++k)
    if (gt.source_vertex[static_cast<size_t>(k)] % 2 == 0) {
      half.source_vertex.push_back(gt.source_vertex[static_cast<size_t>(k)]);
      half.target.push_back(gt.target[static_cast<size_t>(k)]);
    }
  EvaluateOptions opt;
  opt.samples = 40;
  opt.vertex_errors = true;
  // Default: Euclidean per-vertex errors (the chord 2 r sin(angle / 2), r = distance from the
  // z axis: the rotation moves a vertex along its latitude circle); geodesic on request (the
  // great-circle distance 2 asin(r sin(angle / 2))).
  for (const bool geodesic : {false, true}) {
    opt.vertex_errors_geodesic = geodesic;
    const EvaluateResult r = run_evaluate(opt, s, s, map, &half, nullptr);
    const std::string kind = geodesic ? "geodesic" : "Euclidean";
    ASSERT_EQ(r.vertex_errors.size(), static_cast<size_t>(s.num_vertices()))
        << kind << " per-vertex errors: not one value per source vertex";
    EXPECT_EQ(r.vertex_errors_geodesic, geodesic) << "per-vertex errors: wrong distance kind";
    EXPECT_EQ(r.vertex_errors_count, half.size())
        << kind << " per-vertex errors: count differs from the vertices with ground truth";
    const double norm = gt_block(r)["normalisation"].get<double>();
    int checked = 0;
    for (int v = 0; v < s.num_vertices(); ++v) {
      const double e = r.vertex_errors[static_cast<size_t>(v)];
      if (v % 2 == 1) {
        ASSERT_TRUE(std::isnan(e)) << "vertex " << v << " has no ground truth but error " << e;
        continue;
      }
      ASSERT_TRUE(std::isfinite(e)) << "vertex " << v << " has ground truth but no error";
      const double rho = std::hypot(s.V(v, 0), s.V(v, 1));
      const double chord = 2.0 * rho * std::sin(angle / 2);
      const double expect = geodesic ? 2.0 * std::asin(std::min(1.0, chord / 2)) : chord;
      if (rho > 0.3) {
        EXPECT_GT(e, 0.0) << kind << ": a rotated map has zero error at vertex " << v;
        EXPECT_NEAR(e * norm, expect, 0.05 * expect + 0.005)
            << kind << " per-vertex error at vertex " << v
            << " is not its own (wrong order or value)";
        ++checked;
      }
    }
    EXPECT_GT(checked, 150) << "too few vertices checked";
    if (geodesic)  // at the sampled vertices exactly the metrics' sample
      for (size_t j = 0; j < r.evaluated.size(); ++j) {
        const int v = half.source_vertex[static_cast<size_t>(r.evaluated[j])];
        EXPECT_EQ(r.vertex_errors[static_cast<size_t>(v)], r.errors[j])
            << "per-vertex error at sampled vertex " << v << " differs from the metrics' sample";
      }
  }
  opt.vertex_errors_geodesic = true;
  const EvaluateResult r = run_evaluate(opt, s, s, map, &half, nullptr);

  // The text: '#' header lines saying what the values are, then one line per vertex, read back
  // by the report's reader to the same values.
  const std::string text = format_vertex_errors(r);
  const std::vector<std::string> header = leading_comments(text);
  ASSERT_GE(header.size(), 2u) << "errors file: no header describing the values";
  std::string all;
  for (const auto& h : header) all += h + "\n";
  EXPECT_NE(all.find("geodesic"), std::string::npos)
      << "header does not name the distance: " << all;
  EXPECT_NE(all.find("sqrt(target area)"), std::string::npos)
      << "header does not name the normalisation: " << all;
  const Eigen::VectorXd back = parse_vertex_values(text, "errors.txt");
  ASSERT_EQ(back.size(), s.num_vertices())
      << "xparam-report reads a different number of values from the errors file";
  for (int v = 0; v < s.num_vertices(); ++v) {
    const double e = r.vertex_errors[static_cast<size_t>(v)];
    if (std::isnan(e))
      ASSERT_TRUE(std::isnan(back[v])) << "errors file: NaN at vertex " << v << " not kept";
    else
      ASSERT_NEAR(back[v], e, 1e-8 * std::max(1.0, e)) << "errors file: value of vertex " << v;
  }
  EXPECT_EQ(format_vertex_errors(run_evaluate(opt, s, s, map, &half, nullptr)), text)
      << "errors file not deterministic";

  // Euclidean errors (the default, or when the metrics are Euclidean), said so in the header.
  opt.vertex_errors_geodesic = false;
  const std::string euclidean_text =
      format_vertex_errors(run_evaluate(opt, s, s, map, &half, nullptr));
  EXPECT_NE(euclidean_text.find("Euclidean"), std::string::npos)
      << "Euclidean errors file does not say so";
  EXPECT_NE(euclidean_text.find("lower bound of the geodesic"), std::string::npos)
      << "Euclidean errors file beside geodesic metrics does not say what they are";
  opt.euclidean = true;
  opt.vertex_errors_geodesic = true;
  const EvaluateResult e = run_evaluate(opt, s, s, map, &half, nullptr);
  EXPECT_EQ(e.vertex_errors_count, half.size()) << "Euclidean per-vertex errors: count";
  EXPECT_FALSE(e.vertex_errors_geodesic) << "--euclidean metrics must give Euclidean errors";
  for (size_t j = 0; j < e.evaluated.size(); ++j)
    EXPECT_EQ(e.vertex_errors[static_cast<size_t>(
                  half.source_vertex[static_cast<size_t>(e.evaluated[j])])],
              e.errors[j])
        << "Euclidean metrics: per-vertex error differs from the sample";
}

TEST(Evaluate, CliErrorsOutWritesOneValuePerVertex) {
  if (!have_binary()) GTEST_SKIP() << "xparam-evaluate not built";
  const std::string dir = temp_dir("eval-errors-cli");
  const Mesh s = icosphere(2);
  write_mesh(dir + "/s.off", s);
  write_json_document(dir + "/map.json",
                      surface_map_to_json(identity_map(s, s), s.num_faces(), json::object()));
  const std::string base = stage_binary("evaluate") + " -q --source-mesh " + dir +
                           "/s.off --target-mesh " + dir + "/s.off --map " + dir + "/map.json";
  std::string out;
  EXPECT_EQ(run_command(base + " --out " + dir + "/m0.json --errors-out " + dir + "/e0.txt", &out),
            2)
      << "--errors-out without --ground-truth must be a usage error: " << out;
  EXPECT_FALSE(std::filesystem::exists(dir + "/e0.txt")) << "errors file written on a usage error";
  ASSERT_EQ(run_command(base + " --ground-truth identity --samples 10 --out " + dir +
                            "/m.json --errors-out " + dir + "/e.txt",
                        &out),
            0)
      << out;
  ASSERT_EQ(
      run_command(base + " --ground-truth identity --samples 10 --out " + dir + "/m2.json", &out),
      0)
      << out;
  EXPECT_EQ(slurp(dir + "/m.json"), slurp(dir + "/m2.json"))
      << "metrics.json differs with and without --errors-out";
  const Eigen::VectorXd e = parse_vertex_values(slurp(dir + "/e.txt"), "e.txt");
  ASSERT_EQ(e.size(), s.num_vertices()) << "errors file: not one value per source vertex";
  for (int v = 0; v < e.size(); ++v)
    ASSERT_EQ(e[v], 0.0) << "CLI errors file: identity against identity is not 0 at vertex " << v;
}

TEST(Evaluate, CliRejectsBadInputWithExitCode3) {
  if (!have_binary()) GTEST_SKIP() << "xparam-evaluate not built";
  const std::string dir = temp_dir("eval-cli");
  const Mesh s = icosphere(2);
  write_mesh(dir + "/s.off", s);
  const SurfaceMap map = identity_map(s, s);
  json good = surface_map_to_json(map, s.num_faces(), json::object());
  write_json_document(dir + "/good.json", good);
  json short_map = good;
  short_map.erase("source_vertices");
  short_map["target_face"].erase(short_map["target_face"].begin());
  write_json_document(dir + "/short.json", short_map);
  json bad_face = good;
  bad_face["target_face"][0] = 100000;
  write_json_document(dir + "/face.json", bad_face);
  write_text(dir, "gt.txt", "0 1 0 0\n");
  const std::string base = stage_binary("evaluate") + " --source-mesh " + dir +
                           "/s.off --target-mesh " + dir + "/s.off --out " + dir + "/m.json";
  struct Case {
    std::string args, file;
  };
  for (const Case& c :
       {Case{" --map " + dir + "/short.json", "short.json"},
        Case{" --map " + dir + "/face.json", "face.json"},
        Case{" --map " + dir + "/good.json --ground-truth " + dir + "/gt.txt", "gt.txt"}}) {
    std::string out;
    EXPECT_EQ(run_command(base + c.args, &out), 3) << c.args << ": " << out;
    EXPECT_EQ(out.rfind("xparam-evaluate: error: ", 0), 0u) << "message format: " << out;
    EXPECT_NE(out.find(c.file), std::string::npos) << "message names the file: " << out;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << "one line: " << out;
    EXPECT_FALSE(std::filesystem::exists(dir + "/m.json")) << "no output on error";
  }
  std::string out;
  EXPECT_EQ(run_command(base + " --map " + dir + "/good.json --ground-truth identity", &out), 0)
      << out;
  EXPECT_TRUE(std::filesystem::exists(dir + "/m.json")) << "output written";
}
