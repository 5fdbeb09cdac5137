// Reading ground-truth correspondences and part labels for xparam-evaluate.
#pragma once

#include <string>
#include <vector>

#include "common/load_mesh.h"
#include "evaluate.h"

namespace xparam {

/// Reads a ground truth given on the command line as `spec`, auto-detected:
///  * "identity": source vertex i <-> target vertex i (the original vertex counts must agree);
///  * "SRC.vts,TGT.vts": 1-based vertex lists, line k of one <-> line k of the other (one pair
///    per line; equal line counts);
///  * a JSON document with map.json fields (target_face + bary, or position; face -1 = none);
///  * a text file, one line per source vertex (original or repaired count; '#' comments):
///    "face b0 b1 b2" (BeCoS; face of the original target file, -1 = none) or one 0-based
///    target vertex id (-1 = none).
/// Faces re-oriented by load_mesh get their barycentric coordinates permuted to match.
/// Throws InvalidInputError(file, problem) for malformed files, wrong line counts, ids out of
/// range.
GroundTruth read_ground_truth(const std::string& spec, const LoadedMesh& source,
                              const LoadedMesh& target);

/// The files a ground-truth spec names (none for "identity").
std::vector<std::string> ground_truth_files(const std::string& spec);

/// Part id per source face from a parts document (top-level "parts" array; each part's
/// source.core_faces if present, else source_faces; the first part listing a face wins; faces
/// in no part get -1). `overlapping` receives the number of faces listed by several parts.
std::vector<int> read_face_parts(const std::string& path, int source_faces, int* overlapping);

}  // namespace xparam
