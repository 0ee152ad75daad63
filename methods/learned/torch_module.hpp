// The interface of libpcb_torch.so, the one LibTorch translation unit (torch_module.cpp), which
// torchscript_runtime.cpp loads with dlopen on the first model load. Linking LibTorch into every
// executable costs every pcbench process ~1-2 s of start-up (LibTorch registers its operators at
// load) and ~150 MB; loaded on demand, only processes that run a learned stage pay. Plain
// standard types only: no pcbench symbol crosses it, errors come back as strings.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace pcb::learned::torch_module {

/// A float32 tensor going in; coming out, any tensor: `dtype` names its type (c10's name,
/// "Float" for float32), `values` holds its data only when it is float32, and a non-tensor
/// output has is_tensor = false and `dtype` = its IValue kind ("Tuple", "Int", ...).
struct Tensor {
    bool is_tensor = true;
    std::string dtype = "Float";
    std::vector<int64_t> shape;
    std::vector<float> values;
};

/// What forward returned: a tuple of `outputs`, or a single one (`tuple` false).
struct Result {
    bool tuple = false;
    std::vector<Tensor> outputs;
};

struct Api {
    int version;  // kVersion
    /// Loads `path` on the CPU, reading the archive's extra file pcbench.json into `meta` ("" when
    /// absent), the module in eval mode; `arity` = forward's arguments without self. Returns the
    /// handle, or null with `error` (LibTorch's message, first line, no backtrace).
    void* (*load)(const std::string& path, std::string& meta, size_t& arity, std::string& error);
    /// Runs forward (one intra-op, OpenBLAS and inter-op thread; InferenceMode; no graph
    /// optimisation passes; calls serialised). False with `error` when LibTorch throws.
    bool (*forward)(void* handle, const std::vector<Tensor>& inputs, Result& result,
                    std::string& error);
};

inline constexpr int kVersion = 1;
inline constexpr const char* kEntry = "pcb_torch_api";  // extern "C" const Api* pcb_torch_api()

}  // namespace pcb::learned::torch_module
