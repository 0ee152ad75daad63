// Claims of a manifest ("claims": docs/reports.md "Claims"): declarative checks over the cells of
// its tables, such as "A below B in at least k of n cells", "A lowest in every column" or "within
// x of the paper", each evaluated to holds / does not hold / no data with the numbers behind the
// verdict, and written to DIR/claims.md (and into the HTML report).
#pragma once

#include <string>
#include <vector>

#include "harness/tables.hpp"

namespace pcb {

/// Checks what the tables' references and the claims name against the layout the plan gives:
/// a ManifestError with the JSON pointer of the first reference or claim cell that is not there.
/// make_plan calls it, so a bad spec stops `pcbench run` before any run.
void check_report_cells(const Plan& plan);

struct ClaimCheck {  // one cell of a claim
    CellAddress at;
    const ValueSpec* value = nullptr;  // the cell's value (how its numbers print)
    double ours = 0, other = 0;        // other: the compared cell, number, best other or reference
    std::string other_name;            // what `other` is ("Raw point cloud", "paper", ...)
    bool has_data = false, passed = false;
};

struct ClaimResult {
    const ClaimSpec* spec = nullptr;
    std::string verdict;  // "holds", "does not hold", "no data"
    size_t passed = 0, evaluated = 0, without_data = 0, needed = 0;
    std::vector<ClaimCheck> checks;
};

std::vector<ClaimResult> evaluate_claims(const Plan& plan, const std::vector<Table>& tables);

/// The claims as Markdown (a list: verdict, claim, source, k of n, the numbers per cell).
std::string render_claims_markdown(const std::vector<ClaimResult>& claims);
/// The same as an HTML fragment (<ul class="claims">, each item with data-verdict).
std::string render_claims_html(const std::vector<ClaimResult>& claims);

}  // namespace pcb
