// pcbench list: the registry as text (with the mesh catalogue) or as Markdown (docs/catalogue.md
// is that output; a test keeps the committed copy current).
#include <cctype>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <vector>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "datasets/catalogue.hpp"
#include "harness/commands.hpp"

namespace pcb::cli {

namespace {

constexpr StageKind kKinds[] = {StageKind::filter, StageKind::upsampler, StageKind::detector,
                                StageKind::descriptor, StageKind::aligner};

std::string upper(std::string s) {
    for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return s;
}

std::string direction_text(Direction d) {
    return d == Direction::none ? std::string("no direction")
                                : std::string(to_string(d)) + " is better";
}

void print_params(const std::vector<ParamSpec>& params) {
    for (const auto& p : params) {
        std::cout << "    " << p.name << " (" << to_string(p.type);
        if (!is_wildcard(p)) std::cout << ", default " << p.default_value.dump();
        if (p.constraint.describe() != "any") std::cout << ", " << p.constraint.describe();
        if (!p.unit.empty()) std::cout << ", " << p.unit;
        std::cout << "): " << p.doc << "\n";
    }
}

void list_methods(StageKind kind) {
    std::cout << upper(plural(kind)) << "\n";
    for (const auto& [name, m] : Registry::get().methods()) {
        if (m.kind() != kind) continue;
        std::cout << "  " << name << " [" << to_string(m.kind()) << ", v" << m.version
                  << "]: " << m.doc << "\n";
        print_params(m.params);
    }
}

void list_metrics() {
    std::cout << "METRICS\n";
    for (const auto& [name, m] : Registry::get().metrics()) {
        std::cout << "  " << name << " [v" << m.version << "]: " << m.doc << "\n";
        print_params(m.params);
        for (const auto& o : m.outputs)
            std::cout << "    -> " << o.name << " (" << direction_text(o.direction) << ", "
                      << (o.unit.empty() ? "unitless" : o.unit) << (o.timing ? ", timing" : "")
                      << (o.per_stage ? ", also per stage" : "") << (o.pool ? ", pooled form" : "")
                      << "): " << o.doc << "\n";
    }
}

// `pcbench list datasets`: the generators and loaders, then the mesh catalogue from its index
// (extracted and indexed on first use: the only listing that reads anything).
void list_datasets() {
    std::cout << "DATASETS\n";
    for (const auto& [name, d] : Registry::get().datasets()) {
        std::cout << "  " << name << " [" << to_string(d.kind) << ", v" << d.version
                  << "]: " << d.doc << "\n";
        print_params(d.params);
    }
    std::vector<CatalogueEntry> entries;
    try {
        entries = catalogue_entries();
    } catch (const Error& e) {
        std::cout << "CATALOGUE: unavailable: " << e.what() << "\n";
        return;
    }
    size_t meshes = 0, points = 0, unreadable = 0;
    for (const auto& e : entries) {
        (e.kind == CatalogueKind::mesh ? meshes : points)++;
        if (!e.readable()) ++unreadable;
    }
    std::cout << "CATALOGUE: " << meshes << " meshes and " << points << " point sets from "
              << cgal_data_archive() << " (package libcgal-demo), extracted in " << catalogue_dir()
              << "; " << unreadable << " files our readers cannot read\n";
    char line[256];
    std::snprintf(line, sizeof line, "  %-28s %-6s %9s %9s  %s\n", "name", "kind", "vertices",
                  "faces", "file");
    std::cout << line;
    for (const auto& e : entries) {
        if (e.readable()) {
            const std::string v = std::to_string(e.vertices) +
                                  (e.kind == CatalogueKind::points && e.normals ? "n" : "");
            std::snprintf(line, sizeof line, "  %-28s %-6s %9s %9zu  %s\n", e.name.c_str(),
                          to_string(e.kind), v.c_str(), e.faces, e.file.c_str());
            std::cout << line;
        } else {
            std::snprintf(line, sizeof line, "  %-28s %-6s %9s %9s  %s: ", e.name.c_str(),
                          to_string(e.kind), "-", "-", e.file.c_str());
            const std::string prefix = e.file + ": ";  // the error names the file
            const std::string why =
                e.error.rfind(prefix, 0) == 0 ? e.error.substr(prefix.size()) : e.error;
            std::cout << line << "unreadable: " << why << "\n";
        }
    }
    std::cout << "  (vertices of a point set = points; 'n': the file has normals; faces = "
                 "triangles after fan triangulation)\n";
}

// --- Markdown ---

std::string cell(const std::string& text) {  // a Markdown table cell: '|' escaped
    std::string out;
    for (char c : text) {
        if (c == '|') out += '\\';
        out += c == '\n' ? ' ' : c;
    }
    return out;
}

std::string code(const std::string& s) { return "`" + cell(s) + "`"; }

void md_params(std::ostream& out, const std::vector<ParamSpec>& params) {
    if (params.empty()) {
        out << "No parameters.\n\n";
        return;
    }
    out << "| parameter | type | default | allowed | unit | what |\n|---|---|---|---|---|---|\n";
    for (const auto& p : params)
        out << "| " << code(p.name) << " | " << to_string(p.type) << " | "
            << (is_wildcard(p) ? "" : code(p.default_value.dump())) << " | "
            << cell(p.constraint.describe()) << " | " << cell(p.unit) << " | " << cell(p.doc)
            << " |\n";
    out << "\n";
}

std::string anchor(const std::string& title) {  // GitHub's heading anchors
    std::string a;
    for (char c : title) {
        const auto u = static_cast<unsigned char>(c);
        if (std::isalnum(u) || c == '_' || c == '-')
            a += static_cast<char>(std::tolower(u));
        else if (c == ' ')
            a += '-';
    }
    return a;
}

// A row of the summary table: the kind, then every name linked to its section.
template <class Names>
void md_summary_row(std::ostream& out, const std::string& kind, const Names& names) {
    out << "| " << kind << " |";
    std::string sep = " ";
    for (const std::string& name : names) {
        out << sep << "[" << code(name) << "](#" << anchor(name) << ")";
        sep = ", ";
    }
    out << " |\n";
}

template <class Map>
std::vector<std::string> names_of(const Map& m) {
    std::vector<std::string> out;
    for (const auto& kv : m) out.push_back(kv.first);
    return out;
}

std::vector<std::string> method_names(StageKind k) {
    std::vector<std::string> out;
    for (const auto& [name, m] : Registry::get().methods())
        if (m.kind() == k) out.push_back(name);
    return out;
}

void md_methods(std::ostream& out, StageKind k) {
    std::string title = plural(k);
    title[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(title[0])));
    out << "## " << title << "\n\n";
    for (const auto& name : method_names(k)) {
        const MethodInfo& m = *Registry::get().method(name);
        out << "### " << name << "\n\n"
            << to_string(k) << ", version " << m.version << ". " << m.doc << "\n\n";
        md_params(out, m.params);
    }
}

void md_metric(std::ostream& out, const MetricInfo& m) {
    out << "### " << m.name << "\n\nversion " << m.version << ". " << m.doc << "\n\n";
    md_params(out, m.params);
    out << "| reports | direction | unit | what |\n|---|---|---|---|\n";
    for (const auto& o : m.outputs) {
        std::string notes;
        if (o.timing) notes += "; timing";
        if (o.per_stage) notes += "; also per stage as " + o.name + ".<stage>";
        if (o.pool) notes += "; pooled form";
        out << "| " << code(o.name) << " | " << direction_text(o.direction) << " | " << cell(o.unit)
            << " | " << cell(o.doc + notes) << " |\n";
    }
    out << "\n";
}

void md_dataset(std::ostream& out, const DatasetInfo& d) {
    out << "### " << d.name << "\n\n"
        << to_string(d.kind) << (d.is_sequence() ? " (a sequence of posed views)" : "")
        << ", version " << d.version << ". " << d.doc << "\n\n";
    md_params(out, d.params);
}

std::string markdown() {
    const auto& reg = Registry::get();
    std::ostringstream out;
    out << "# Methods, metrics and datasets\n\n"
           "Generated by `pcbench list --format md` from the registry (do not edit: a test "
           "fails when this copy differs from the binary's output). `pcbench list` prints the "
           "same as text, with the mesh catalogue.\n\n";
    out << "| kind | names |\n|---|---|\n";
    for (StageKind k : kKinds) md_summary_row(out, plural(k), method_names(k));
    md_summary_row(out, "metrics", names_of(reg.metrics()));
    md_summary_row(out, "datasets", names_of(reg.datasets()));
    out << "\n";
    for (StageKind k : kKinds) md_methods(out, k);
    out << "## Metrics\n\n";
    for (const auto& kv : reg.metrics()) md_metric(out, kv.second);
    out << "## Datasets\n\n";
    for (const auto& kv : reg.datasets()) md_dataset(out, kv.second);
    std::string text = out.str();
    while (text.size() > 1 && text[text.size() - 1] == '\n' && text[text.size() - 2] == '\n')
        text.pop_back();
    return text;
}

}  // namespace

int list(const std::string& what, const std::string& format) {
    if (format == "md") {
        if (what != "all")
            throw Error("list --format md prints the whole registry; leave out '" + what + "'");
        std::cout << markdown();
        return 0;
    }
    if (format != "text") throw Error("list --format: expected text or md, got '" + format + "'");
    for (StageKind k : kKinds)
        if (what == "all" || what == "methods" || what == plural(k)) list_methods(k);
    if (what == "metrics" || what == "all") list_metrics();
    if (what == "datasets" || what == "all") list_datasets();
    return 0;
}

}  // namespace pcb::cli
