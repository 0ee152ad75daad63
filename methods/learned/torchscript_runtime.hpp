// The TorchScript runtime of the learned methods (contract pcbench-learned/1, docs/learned.md):
// loading a model with the metadata stored in it (`pcbench.json`), checking that metadata, and
// calling the model on plain float arrays with its outputs checked. LibTorch-free: LibTorch is
// behind libpcb_torch.so (torch_module.{hpp,cpp}, the one TU that includes it), opened with
// dlopen on the first model load, so processes that run no learned stage never load LibTorch.
//
// Errors are pcb::Error naming the model file (and the metadata field): a missing, corrupt or
// non-TorchScript file, a missing or unparsable pcbench.json, a field that is missing, of the
// wrong type or value, an output of the wrong arity, dtype or shape, a non-finite output value.
// LibTorch's own exceptions never escape (they are rethrown as pcb::Error with the file name).
//
// Threads: a call runs on one thread (one LibTorch intra-op and one OpenBLAS thread, one inter-op
// thread), whatever the stage's `threads`: OpenBLAS's sgemm at 2 threads gave outputs not
// bitwise equal to 1 thread's (LibTorch's own intra-op threads did not change them), so results
// would otherwise depend on the thread count (torch_module.cpp). The graph executor's
// optimisation passes are off, so the first call and every later one run the same kernels.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "methods/learned/model_meta.hpp"

namespace pcb::learned {

/// A model's outputs for one detector call: kp (M x 3, row-major) and score (M).
struct DetectorOutput {
    std::vector<float> kp, score;
};

/// A loaded, checked model. Calls are serialised process-wide (LibTorch's and OpenBLAS's thread
/// counts are global), so a Model may be shared between threads.
class Model {
public:
    struct Impl;
    explicit Model(std::shared_ptr<Impl> impl);
    const ModelMeta& meta() const;
    const std::string& path() const;    // the resolved file
    const std::string& sha256() const;  // of the file's content
    /// forward(xyz[1,N,3], feat[1,N,F], nodes[1,M,3]) -> (kp[1,M,3], score[1,M]). `xyz` holds
    /// N x 3, `feat` N x F (F = meta().features.size()), `nodes` M x 3 floats, row-major.
    DetectorOutput detect(const std::vector<float>& xyz, const std::vector<float>& feat,
                          const std::vector<float>& nodes) const;
    /// forward(xyz[1,N,3], feat[1,N,F], kp[1,K,3]) -> desc[1,K,D] (D = meta().dim), returned as
    /// K x D floats; every row must be finite and of unit length (to 1e-3).
    std::vector<float> describe(const std::vector<float>& xyz, const std::vector<float>& feat,
                                const std::vector<float>& kp) const;
    /// forward(patch[B,P,3]) -> [B,rP,3] (r = meta().up_ratio): `patches` holds B x P x 3
    /// floats, row-major; returns B x rP x 3.
    std::vector<float> upsample(const std::vector<float>& patches, int64_t batch,
                                int64_t points) const;

private:
    std::shared_ptr<Impl> impl_;
};

/// The model a `model` parameter names (core/model_path.hpp resolve_model_path), loaded once per
/// process for each (resolved path, content SHA-256) and checked to be of `expected` kind.
/// `method` prefixes the errors that are not about the file ("usip: set `model`").
std::shared_ptr<const Model> load_model(const std::string& model, ModelKind expected,
                                        const std::string& method);

/// Models loaded so far by this process (distinct path + content), for the tests of the cache.
size_t loaded_model_count();

}  // namespace pcb::learned
