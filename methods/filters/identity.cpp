// identity: returns its input unchanged ("Raw point cloud" rows of the papers' tables).
#include "core/registry.hpp"

namespace pcb {
namespace {

struct Identity final : CloudStage {
    explicit Identity(const Params&) {}
    Cloud apply(const Cloud& input, Context&) const override { return input; }
};

PCB_REGISTER_FILTER("identity", Identity, 1, "returns the input cloud unchanged");

}  // namespace
}  // namespace pcb
