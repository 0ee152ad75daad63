#include "harness/html_report.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <system_error>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "harness/collect.hpp"

namespace pcb {

namespace fs = std::filesystem;

namespace {

// Nothing but inline style and script, and images as data: URLs.
const char* kCsp =
    "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; "
    "style-src 'unsafe-inline'; script-src 'unsafe-inline'\">\n";

const char* kCss =
    R"(body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,Helvetica,Arial,sans-serif;margin:1.5em auto;max-width:1400px;padding:0 1em;color:#222;line-height:1.4}
h1{margin-bottom:.2em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
nav a{margin-right:1em}
table{border-collapse:collapse;margin:.5em 0 1em;font-size:90%}
th,td{border:1px solid #ccc;padding:.2em .5em;text-align:left;vertical-align:top}
thead th{background:#f0f0f0}td[data-number]{text-align:right;font-variant-numeric:tabular-nums}
caption{font-weight:bold;text-align:left;padding:.2em 0}
tr.block th{background:#f7f7f7}p.note{color:#555;font-size:90%}
.claims{list-style:none;padding-left:0}.claim{margin:.3em 0;padding:.2em .5em;border-left:.4em solid #999}
.claim.holds{border-color:#2a2}.claim.fails{border-color:#c22}.claim.nodata{border-color:#999;color:#555}
.claim summary{cursor:pointer}.missing{color:#a60}
img.plot{max-width:100%;border:1px solid #ddd}
pre{background:#f7f7f7;border:1px solid #ddd;padding:.5em;overflow:auto;white-space:pre-wrap;word-break:break-word}
#runs-table th{cursor:pointer;user-select:none}
#runs-table th[aria-sort=ascending]::after{content:" \25B2"}
#runs-table th[aria-sort=descending]::after{content:" \25BC"}
#runs-table td.num{text-align:right;font-variant-numeric:tabular-nums}
tr.bad td{background:#fff0f0}.st{font-weight:bold}
#runs-filter{padding:.2em .4em;min-width:20em}#runs-count{margin-left:1em;color:#555}
.err{white-space:pre-wrap;font-family:monospace;font-size:90%}
)";

// Sorting by a click on a header (numbers when both cells are numbers, else text; again: the
// other way) and filtering by the text of a row (#filter=TEXT opens the page filtered).
const char* kJs = R"((function(){
var t=document.getElementById('runs-table');if(!t)return;
var tb=t.tBodies[0],rows=Array.prototype.slice.call(tb.rows),n=rows.length;
var f=document.getElementById('runs-filter'),c=document.getElementById('runs-count');
var txt=rows.map(function(r){return Array.prototype.map.call(r.cells,function(x){return x.textContent;}).join('\t').toLowerCase();});
rows.forEach(function(r,i){r._t=txt[i];});
function num(s){s=s.trim();return s===''?NaN:Number(s);}
function apply(){var q=f.value.toLowerCase(),k=0;rows.forEach(function(r){var on=r._t.indexOf(q)>=0;r.hidden=!on;if(on)k++;});c.textContent=k+' of '+n+' runs';}
f.addEventListener('input',apply);
var hs=t.tHead.rows[0].cells;
Array.prototype.forEach.call(hs,function(h,i){h.title='sort';h.addEventListener('click',function(){
var asc=h.getAttribute('aria-sort')!=='ascending';
Array.prototype.forEach.call(hs,function(o){o.removeAttribute('aria-sort');});
h.setAttribute('aria-sort',asc?'ascending':'descending');
rows.sort(function(a,b){var x=a.cells[i].textContent,y=b.cells[i].textContent,p=num(x),q=num(y);
var d=(!isNaN(p)&&!isNaN(q))?p-q:x.localeCompare(y);return asc?d:-d;});
rows.forEach(function(r){tb.appendChild(r);});});});
var m=location.hash.match(/^#filter=(.*)$/);if(m){try{f.value=decodeURIComponent(m[1]);}catch(e){f.value=m[1];}}
apply();})();
)";

// Caps that keep index.html a few MB whatever the folder holds.
constexpr size_t kMaxFailedListed = 1000;
constexpr size_t kMaxErrorChars = 600;

std::string esc(const std::string& s) { return html_escape(s); }

std::string page_head(const std::string& title) {
    std::string s = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
    s += kCsp;
    s += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>" +
         esc(title) + "</title>\n<style>\n" + kCss + "</style>\n</head>\n<body>\n";
    return s;
}

std::string number_text(double v) {
    if (std::isnan(v)) return "nan";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    return format_number(v);
}

// The runs table's numbers: 6 significant digits (the run's page and runs.csv hold every digit),
// which keeps the index of a few thousand runs to a few MB.
std::string short_number_text(double v) {
    if (!std::isfinite(v)) return number_text(v);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

std::string axis_text(const ojson& v) {
    if (v.is_null()) return "";
    if (v.is_string()) return v.get<std::string>();
    return v.dump(-1, ' ', false, ojson::error_handler_t::replace);
}

std::string pretty(const ojson& j) {
    return j.dump(2, ' ', false, ojson::error_handler_t::replace);
}

// `s` cut to `max` bytes (not inside a UTF-8 sequence), with a note when cut.
std::string shortened(const std::string& s, size_t max) {
    if (s.size() <= max) return s;
    size_t n = max;
    while (n > 0 && (static_cast<unsigned char>(s[n]) & 0xC0) == 0x80) --n;
    return s.substr(0, n) + " … (" + std::to_string(s.size() - n) +
           " more bytes on the run's page)";
}

// A path segment for an href: unreserved characters as they are, others %XX.
std::string url_segment(const std::string& s) {
    static const char* hex = "0123456789ABCDEF";
    std::string out;
    for (unsigned char c : s) {
        if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
            out += static_cast<char>(c);
        } else {
            out += '%';
            out += hex[c >> 4];
            out += hex[c & 15];
        }
    }
    return out;
}

const std::vector<std::string>& status_order() {
    static const std::vector<std::string> order = {
        status::ok,      status::failed,        status::timeout,
        status::crashed, status::out_of_memory, status::missing};
    return order;
}

// "6 runs: 5 ok, 1 failed".
std::string status_summary(const std::vector<RunRecord>& records) {
    std::map<std::string, size_t> counts;
    std::vector<std::string> others;
    for (const auto& r : records) {
        if (counts[r.status]++ == 0 && std::find(status_order().begin(), status_order().end(),
                                                 r.status) == status_order().end())
            others.push_back(r.status);
    }
    std::vector<std::string> order = status_order();
    order.insert(order.end(), others.begin(), others.end());
    std::ostringstream s;
    s << records.size() << (records.size() == 1 ? " run" : " runs");
    bool first = true;
    for (const auto& st : order) {
        const auto it = counts.find(st);
        if (it == counts.end() || it->second == 0) continue;
        s << (first ? ": " : ", ") << "<span class=\"count\" data-status=\"" << esc(st) << "\">"
          << it->second << " " << esc(st) << "</span>";
        first = false;
    }
    return s.str();
}

std::string named_values_table(const NamedValues& values, const char* cls, bool counts = false) {
    if (values.empty()) return "<p>none</p>\n";
    std::ostringstream s;
    s << "<table class=\"" << cls
      << "\">\n<thead><tr><th>name</th><th>value</th></tr></thead>\n<tbody>\n";
    for (const auto& [name, v] : values)
        s << "<tr><th scope=\"row\">" << esc(name) << "</th><td data-number>"
          << esc(counts && std::isfinite(v) ? format_count(v) : number_text(v)) << "</td></tr>\n";
    s << "</tbody>\n</table>\n";
    return s.str();
}

std::string run_page(const Plan& plan, const RunRecord& r) {
    std::ostringstream s;
    s << page_head("run " + r.run_id + " — " + plan.name);
    s << "<p><a href=\"../index.html\">← back to the report of " << esc(plan.name)
      << "</a> · <a href=\"../index.html#runs\">all runs</a></p>\n";
    s << "<h1>Run <code id=\"run-id\">" << esc(r.run_id) << "</code></h1>\n";
    s << "<p>experiment <b>" << esc(r.experiment.empty() ? plan.name : r.experiment) << "</b>, run "
      << r.index << ", status <b class=\"st\" data-status=\"" << esc(r.status) << "\">"
      << esc(r.status) << "</b></p>\n";
    if (r.error) s << "<h2>Error</h2>\n<pre class=\"err\">" << esc(*r.error) << "</pre>\n";
    s << "<section id=\"axes\">\n<h2>Axes</h2>\n";
    if (!r.axes.is_object() || r.axes.empty()) {
        s << "<p>none</p>\n";
    } else {
        s << "<table "
             "class=\"axes\">\n<thead><tr><th>axis</th><th>value</th></tr></thead>\n<tbody>\n";
        for (const auto& [k, v] : r.axes.items())
            s << "<tr><th scope=\"row\">" << esc(k) << "</th><td>" << esc(axis_text(v))
              << "</td></tr>\n";
        s << "</tbody>\n</table>\n";
    }
    s << "</section>\n<section id=\"metrics\">\n<h2>Metrics</h2>\n"
      << named_values_table(r.metrics, "metrics") << "</section>\n";
    s << "<section id=\"timings\">\n<h2>Timings (s)</h2>\n"
      << named_values_table(r.timings_s, "timings") << "</section>\n";
    s << "<section id=\"counts\">\n<h2>Counts</h2>\n"
      << named_values_table(r.counts, "counts", true) << "</section>\n";
    s << "<section id=\"provenance\">\n<h2>Provenance</h2>\n";
    if (r.provenance.is_null())
        s << "<p>none recorded</p>\n";
    else
        s << "<pre>" << esc(pretty(r.provenance)) << "</pre>\n";
    s << "</section>\n<section id=\"record\">\n<h2>Record</h2>\n<pre id=\"record-json\">"
      << esc(pretty(to_json(r))) << "</pre>\n</section>\n</body>\n</html>\n";
    return s.str();
}

std::string claims_section(const std::vector<ClaimResult>& claims) {
    std::string s = "<section id=\"claims\">\n<h2>Claims</h2>\n";
    if (claims.empty())
        s += "<p>no claims declared</p>\n";
    else
        s += render_claims_html(claims);
    return s + "</section>\n";
}

std::string tables_section(const std::vector<Table>& tables) {
    std::string s = "<section id=\"tables\">\n<h2>Tables</h2>\n";
    if (tables.empty()) s += "<p>no tables declared</p>\n";
    for (const auto& t : tables) s += "<div class=\"table-wrap\">\n" + render_html(t) + "</div>\n";
    return s + "</section>\n";
}

std::string plots_section(const std::string& dir, const std::vector<PlotData>& plots) {
    std::ostringstream s;
    s << "<section id=\"plots\">\n<h2>Plots</h2>\n";
    if (plots.empty()) s << "<p>no plots declared</p>\n";
    for (const auto& p : plots) {
        const std::string file = p.spec ? p.spec->file : "";
        const std::string title = p.spec ? p.spec->title : file;
        s << "<figure class=\"plot\" data-plot=\"" << esc(file) << "\">\n<h3>" << esc(title)
          << "</h3>\n";
        const fs::path png = fs::path(dir) / (file + ".png");
        std::error_code ec;
        if (!file.empty() && fs::is_regular_file(png, ec)) {
            s << "<img class=\"plot\" alt=\"" << esc(title) << "\" src=\"data:image/png;base64,"
              << base64_encode(read_file(png.string())) << "\">\n";
        } else {
            s << "<p class=\"missing\">plot not drawn yet (" << esc(file)
              << ".png): run <code>scripts/plot.py " << esc(dir)
              << "</code>, then this report again</p>\n";
        }
        if (!p.skipped.empty()) {
            s << "<p class=\"note\">" << p.skipped.size()
              << " point(s) not drawn:</p>\n<ul class=\"skipped\">\n";
            for (const auto& k : p.skipped) s << "<li>" << esc(k) << "</li>\n";
            s << "</ul>\n";
        }
        s << "</figure>\n";
    }
    s << "</section>\n";
    return s.str();
}

std::string failed_section(const std::vector<RunRecord>& records) {
    std::ostringstream s;
    s << "<section id=\"failed-runs\">\n<h2>Failed runs</h2>\n";
    size_t total = 0, listed = 0;
    std::ostringstream items;
    for (const auto& r : records) {
        if (r.ok()) continue;
        ++total;
        if (listed == kMaxFailedListed) continue;
        ++listed;
        items << "<li data-run=\"" << esc(r.run_id) << "\"><a href=\"runs/"
              << esc(run_page_name(r.run_id)) << "\"><code>" << esc(r.run_id)
              << "</code></a> <b class=\"st\" data-status=\"" << esc(r.status) << "\">"
              << esc(r.status) << "</b>";
        if (r.error)
            items << ": <span class=\"err\">" << esc(shortened(*r.error, kMaxErrorChars))
                  << "</span>";
        items << "</li>\n";
    }
    if (total == 0) {
        s << "<p>none</p>\n";
    } else {
        if (listed < total)
            s << "<p class=\"note\">the first " << listed << " of " << total
              << " runs that did not succeed:</p>\n";
        s << "<ul class=\"failed\">\n" << items.str() << "</ul>\n";
    }
    s << "</section>\n";
    return s.str();
}

std::string runs_section(const Plan& plan, const std::vector<RunRecord>& records) {
    // Axes: the plan's, then any other a record has; those whose value differs between runs
    // become columns, the others are listed once.
    std::vector<std::string> axes = plan.axis_names;
    std::set<std::string> seen(axes.begin(), axes.end());
    for (const auto& r : records)
        if (r.axes.is_object())
            for (const auto& [k, v] : r.axes.items())
                if (seen.insert(k).second) axes.push_back(k);
    auto value_of = [](const RunRecord& r, const std::string& axis) {
        if (!r.axes.is_object()) return std::string();
        const auto it = r.axes.find(axis);
        return it == r.axes.end() ? std::string() : axis_text(*it);
    };
    std::vector<std::string> varying;
    std::vector<std::pair<std::string, std::string>> constant;
    for (const auto& a : axes) {
        const std::string first = records.empty() ? "" : value_of(records[0], a);
        bool differs = false;
        for (const auto& r : records)
            if (value_of(r, a) != first) {
                differs = true;
                break;
            }
        if (differs)
            varying.push_back(a);
        else
            constant.emplace_back(a, first);
    }
    const size_t shown = std::min(records.size(), kMaxIndexRuns);
    std::vector<std::string> metrics;
    std::set<std::string> seen_metrics;
    for (size_t i = 0; i < shown; ++i)
        for (const auto& [name, v] : records[i].metrics)
            if (seen_metrics.insert(name).second) metrics.push_back(name);

    std::ostringstream s;
    s << "<section id=\"runs\">\n<h2>Runs</h2>\n";
    if (records.empty()) {
        s << "<p>no runs</p>\n</section>\n";
        return s.str();
    }
    if (!constant.empty()) {
        s << "<p>the same in every run:</p>\n<ul class=\"constant-axes\">\n";
        for (const auto& [a, v] : constant)
            s << "<li><b>" << esc(a) << "</b> = " << esc(v) << "</li>\n";
        s << "</ul>\n";
    }
    if (shown < records.size())
        s << "<p class=\"note\" id=\"runs-truncated\">the table holds the first " << shown << " of "
          << records.size()
          << " runs (every run has its page under runs/; runs.csv has them all)</p>\n";
    s << "<p><label>filter <input id=\"runs-filter\" type=\"search\" "
         "placeholder=\"text in a row\"></label><span id=\"runs-count\">"
      << shown << " of " << shown << " runs</span></p>\n";
    s << "<table id=\"runs-table\">\n<thead><tr><th>run</th><th>status</th>";
    for (const auto& a : varying) s << "<th>" << esc(a) << "</th>";
    for (const auto& m : metrics) s << "<th>" << esc(m) << "</th>";
    s << "</tr></thead>\n<tbody>\n";
    for (size_t i = 0; i < shown; ++i) {
        const RunRecord& r = records[i];
        s << (r.ok() ? "<tr>" : "<tr class=\"bad\">") << "<td><a href=\"runs/"
          << esc(run_page_name(r.run_id)) << "\">" << esc(r.run_id) << "</a></td><td>"
          << esc(r.status) << "</td>";
        for (const auto& a : varying) {
            const std::string v = value_of(r, a);
            double x = 0;
            s << (text_number(v, x) ? "<td class=\"num\">" : "<td>") << esc(v) << "</td>";
        }
        for (const auto& m : metrics) {
            const auto v = r.metrics.get(m);
            if (v)
                s << "<td class=\"num\">" << esc(short_number_text(*v)) << "</td>";
            else
                s << "<td></td>";
        }
        s << "</tr>\n";
    }
    s << "</tbody>\n</table>\n</section>\n";
    return s.str();
}

// The first Markdown heading of `path` ("# Title" -> "Title"), or "".
std::string first_heading(const fs::path& path) {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) return "";
    std::istringstream in(read_file(path.string()));
    std::string line;
    while (std::getline(in, line)) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line.empty() || line[0] != '#') continue;
        const size_t b = line.find_first_not_of("# \t");
        return b == std::string::npos ? "" : line.substr(b);
    }
    return "";
}

}  // namespace

std::string base64_encode(const std::string& bytes) {
    static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((bytes.size() + 2) / 3 * 4);
    size_t i = 0;
    for (; i + 2 < bytes.size(); i += 3) {
        const uint32_t n = (static_cast<unsigned char>(bytes[i]) << 16) |
                           (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                           static_cast<unsigned char>(bytes[i + 2]);
        out += table[(n >> 18) & 63];
        out += table[(n >> 12) & 63];
        out += table[(n >> 6) & 63];
        out += table[n & 63];
    }
    if (i < bytes.size()) {
        uint32_t n = static_cast<unsigned char>(bytes[i]) << 16;
        const bool two = i + 1 < bytes.size();
        if (two) n |= static_cast<unsigned char>(bytes[i + 1]) << 8;
        out += table[(n >> 18) & 63];
        out += table[(n >> 12) & 63];
        out += two ? table[(n >> 6) & 63] : '=';
        out += '=';
    }
    return out;
}

std::string run_page_name(const std::string& run_id) {
    std::string name;
    for (unsigned char c : run_id)
        name += (std::isalnum(c) || c == '-' || c == '_' || c == '.') ? static_cast<char>(c) : '_';
    if (name.empty() || name[0] == '.') name = "_" + name;
    return name + ".html";
}

void write_html_report(const std::string& dir, const Plan& plan,
                       const std::vector<RunRecord>& records, const std::vector<Table>& tables,
                       const std::vector<ClaimResult>& claims, const std::vector<PlotData>& plots) {
    const fs::path report = fs::path(dir) / "report", runs = report / "runs";
    std::error_code mk;
    fs::create_directories(runs, mk);
    if (mk) throw Error(runs.string() + ": cannot create the folder: " + mk.message());

    std::ostringstream s;
    s << page_head(plan.name + " — pcbench report");
    s << "<section id=\"header\">\n<h1>" << esc(plan.name) << "</h1>\n";
    if (!plan.description.empty())
        s << "<p class=\"description\">" << esc(plan.description) << "</p>\n";
    s << "<p id=\"status-counts\">" << status_summary(records) << "</p>\n";
    s << "<nav><a href=\"#claims\">Claims</a><a href=\"#tables\">Tables</a><a "
         "href=\"#plots\">Plots</a><a href=\"#failed-runs\">Failed runs</a><a "
         "href=\"#runs\">Runs</a></nav>\n</section>\n";
    s << claims_section(claims) << tables_section(tables) << plots_section(dir, plots)
      << failed_section(records) << runs_section(plan, records);
    s << "<script>\n" << kJs << "</script>\n</body>\n</html>\n";
    atomic_write_string((report / "index.html").string(), s.str());

    std::set<std::string> written;
    for (const auto& r : records) {
        const std::string name = run_page_name(r.run_id);
        written.insert(name);
        atomic_write_string((runs / name).string(), run_page(plan, r));
    }
    // Pages of runs the plan no longer has.
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(runs, ec)) {
        const std::string name = e.path().filename().string();
        if (e.is_regular_file(ec) && e.path().extension() == ".html" && !written.count(name))
            fs::remove(e.path(), ec);
    }
}

void write_reports_index(const std::string& reports_dir) {
    std::vector<std::string> names;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(reports_dir, ec))
        if (e.is_directory(ec) && fs::is_regular_file(e.path() / "index.html", ec))
            names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    std::ostringstream s;
    s << page_head("pcbench reports");
    s << "<h1>Reports</h1>\n";
    if (names.empty()) {
        s << "<p>no reports</p>\n";
    } else {
        s << "<ul class=\"reports\">\n";
        for (const auto& n : names) {
            s << "<li><a href=\"" << esc(url_segment(n)) << "/index.html\">" << esc(n) << "</a>";
            const std::string heading = first_heading(fs::path(reports_dir) / n / "README.md");
            if (!heading.empty()) s << " — " << esc(heading);
            s << "</li>\n";
        }
        s << "</ul>\n";
    }
    s << "</body>\n</html>\n";
    atomic_write_string((fs::path(reports_dir) / "index.html").string(), s.str());
}

}  // namespace pcb
