// Stage outputs kept on disk (`pcbench run --keep-outputs`): what a run's metrics read
// (harness/pipeline.hpp ChainOutputs), so a metric added to the manifest later is computed from
// them instead of running the stages again (`pcbench rescore`).
//
// Content-addressed: each cloud or keypoint set is one file DIR/outputs/<sha256>.bin named by
// the SHA-256 of its bytes, so runs that share an output (every detector after one GNG network)
// share the file, a file is written once (atomically) and never changed, and a damaged file is
// detected on reading (its bytes no longer hash to its name). The record's "outputs" object
// names them: {"pred": sha, "cloud_b": sha, "keypoints_a": sha, "keypoints_b": sha, "alignment":
// {...}, "stage_time_s": {...}} (keys absent when the run has no such output).
//
// File layout (little-endian): "PCBOUT1\n", a byte kind (1 cloud, 2 keypoints), a byte of field
// flags (cloud: 1 normals, 2 colours, 4 intensity; keypoints: 1 source indices, 2 responses), a
// uint64 count, then the arrays in that order: points (3 float32 each), normals (3 float32),
// colours (3 uint8), intensity (float32) | points (3 float32), source indices (int64),
// responses (float32).
#pragma once

#include <optional>
#include <string>

#include "harness/pipeline.hpp"
#include "harness/stage_cache.hpp"

namespace pcb {

std::string outputs_dir(const std::string& out_dir);

/// Writes `out`'s clouds and keypoints under DIR/outputs (those already there are kept) and
/// returns the record's "outputs" object.
ojson store_outputs(const std::string& out_dir, const ChainOutputs& out);

/// The outputs a record's "outputs" object names, read back bit for bit; nullopt (with the
/// reason in `why`) when the record has none or a file is missing or damaged.
std::optional<ChainOutputs> load_outputs(const std::string& out_dir, const RunRecord& record,
                                         std::string& why);

/// Serialisation of one cloud / keypoint set (the file's bytes), for tests.
std::string encode_cloud(const Cloud& c);
Cloud decode_cloud(const std::string& bytes, const std::string& where);
std::string encode_keypoints(const Keypoints& k);
Keypoints decode_keypoints(const std::string& bytes, const std::string& where);

/// One stage-cache output (harness/stage_cache.hpp disk tier) as its file's bytes, and back:
/// "PCBSTG1\n", then length-prefixed (uint64) chunks: a JSON head {seconds, counts, keypoints[,
/// features: {descriptor, dim}]}, the cloud (encode_cloud), the keypoints (encode_keypoints) when
/// it has them, and a descriptor's rows (uint64 count, then the floats) when it has features.
std::string encode_stage_output(const StageOutput& o);
StageOutput decode_stage_output(const std::string& bytes, const std::string& where);

}  // namespace pcb
