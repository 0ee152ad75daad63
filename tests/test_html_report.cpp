// The HTML report (harness/html_report.hpp) over records fabricated by hand for an inline
// manifest: what index.html and the run pages hold, that they name no URL, the cap on the runs
// table, the reports index; then the page in headless Chromium: its DOM after the inline script
// ran (filtering through #filter=), that the browser requested nothing but local files (from
// its net log), and a screenshot.
#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/fs.hpp"
#include "harness/html_report.hpp"
#include "harness/manifest.hpp"
#include "harness/plots.hpp"
#include "harness/report_claims.hpp"
#include "harness/tables.hpp"
#include "test_util.hpp"

namespace {

using pcb::ojson;
namespace fs = std::filesystem;

const char* kManifest = R"({
  "name": "html_report_test", "seed": 5,
  "description": "Two filters on a bunny <sample> & a claim",
  "dataset": {"generator": "mesh_sample", "params": {"mesh": "bunny00", "points": 50, "gt_points": 50}},
  "stages": {"filter": [{"method": "identity", "label": "Raw"},
                        {"method": "random_sample", "params": {"ratio": 0.5}, "label": "Half <50%>"}]},
  "metrics": ["chamfer_l1_avg", "points_out"],
  "tables": [{"id": "chamfer", "title": "Chamfer & friends", "rows": "filter",
              "value": "chamfer_l1_avg", "digits": 3}],
  "claims": [{"id": "raw_small", "claim": "Raw chamfer below one", "table": "chamfer",
              "check": "below", "a": {"row": "Raw"}, "than": 1.0}],
  "plots": [{"title": "Points kept", "x": "filter", "y": "points_out", "type": "bar",
             "file": "points_kept"}]
})";

const char* kError = "stage 'filter': bad <ratio> & \"more\"";

// A valid 1x1 PNG.
const std::string kTinyPng(
    "\x89\x50\x4e\x47\x0d\x0a\x1a\x0a\x00\x00\x00\x0d\x49\x48\x44\x52\x00\x00\x00\x01\x00\x00"
    "\x00\x01\x08\x06\x00\x00\x00\x1f\x15\xc4\x89\x00\x00\x00\x0d\x49\x44\x41\x54\x78\xda\x63"
    "\x64\x60\xf8\x5f\x0f\x00\x02\x87\x01\x80\xeb\x47\xba\x92\x00\x00\x00\x00\x49\x45\x4e\x44"
    "\xae\x42\x60\x82",
    70);

struct Report {
    pcb::Plan plan;
    std::vector<pcb::RunRecord> records;
    std::vector<pcb::Table> tables;
    std::vector<pcb::ClaimResult> claims;
    std::vector<pcb::PlotData> plots;
};

// Run 0 (Raw) ok, run 1 (Half) failed.
Report make_report() {
    Report r{pcb::make_plan(ojson::parse(kManifest), "m.json"), {}, {}, {}, {}};
    for (const auto& run : r.plan.runs) {
        pcb::RunRecord rec;
        rec.run_id = run.run_id;
        rec.experiment = r.plan.name;
        rec.index = run.index;
        rec.axes = run.axes;
        rec.metrics.set("chamfer_l1_avg", run.index == 0 ? 0.125 : 7.5);
        rec.metrics.set("points_out", run.index == 0 ? 50 : 25);
        rec.counts.set("points_in", 50);
        rec.provenance = {{"host", "test-host"}, {"version", "0.0-test"}};
        if (run.index == 1) rec.fail("failed", kError);
        r.records.push_back(rec);
    }
    r.tables = pcb::build_tables(r.plan, r.records);
    r.claims = pcb::evaluate_claims(r.plan, r.tables);
    r.plots = pcb::build_plots(r.plan, r.records);
    return r;
}

void write_report(const std::string& dir, const Report& r) {
    pcb::write_html_report(dir, r.plan, r.records, r.tables, r.claims, r.plots);
}

size_t count_of(const std::string& text, const std::string& what) {
    size_t n = 0;
    for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
}

void expect_no_url(const std::string& html, const std::string& where) {
    EXPECT_EQ(html.find("http://"), std::string::npos) << where;
    EXPECT_EQ(html.find("https://"), std::string::npos) << where;
    EXPECT_EQ(html.find("//cdn"), std::string::npos) << where;
    EXPECT_EQ(html.find("@import"), std::string::npos) << where;
    EXPECT_EQ(html.find("url("), std::string::npos) << where;
}

const char* kCspMeta =
    "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; "
    "style-src 'unsafe-inline'; script-src 'unsafe-inline'\">";

class HtmlReport : public pcb::test::TempDirTest {};

TEST_F(HtmlReport, IndexHoldsEverySectionAndNoUrl) {
    const Report r = make_report();
    ASSERT_EQ(r.records.size(), 2u);
    ASSERT_EQ(r.tables.size(), 1u);
    ASSERT_EQ(r.claims.size(), 1u);
    EXPECT_EQ(r.claims[0].verdict, "holds");
    const std::string dir = path("out");
    write_report(dir, r);
    const std::string html = pcb::read_file(dir + "/report/index.html");

    EXPECT_NE(html.find(kCspMeta), std::string::npos);
    for (const char* id : {"header", "claims", "tables", "plots", "failed-runs", "runs"})
        EXPECT_NE(html.find(std::string("<section id=\"") + id + "\">"), std::string::npos) << id;
    EXPECT_NE(html.find("<h1>html_report_test</h1>"), std::string::npos);
    EXPECT_NE(html.find("Two filters on a bunny &lt;sample&gt; &amp; a claim"), std::string::npos);
    EXPECT_NE(html.find("2 runs: "), std::string::npos);
    EXPECT_NE(html.find(">1 ok</span>"), std::string::npos);
    EXPECT_NE(html.find(">1 failed</span>"), std::string::npos);

    // Tables: the title and every cell's text, escaped; the failed run's cell is empty.
    EXPECT_NE(html.find("<caption>Chamfer &amp; friends</caption>"), std::string::npos);
    EXPECT_NE(html.find("data-table=\"chamfer\""), std::string::npos);
    const pcb::Table& t = r.tables[0];
    ASSERT_EQ(t.rows.size(), 2u);
    for (size_t row = 0; row < t.rows.size(); ++row) {
        EXPECT_NE(html.find(">" + pcb::html_escape(t.rows[row].key) + "</th>"), std::string::npos);
        const std::string cell = pcb::cell_text(t.cell(row, 0, 0), t.spec->values[0], "—");
        EXPECT_NE(html.find(">" + pcb::html_escape(cell) + "</td>"), std::string::npos) << cell;
    }
    EXPECT_NE(html.find("Half &lt;50%&gt;"), std::string::npos);
    EXPECT_EQ(html.find("Half <50%>"), std::string::npos);
    EXPECT_NE(html.find(">0.125</td>"), std::string::npos);

    // Claims.
    EXPECT_NE(html.find("data-claim=\"raw_small\""), std::string::npos);
    EXPECT_NE(html.find("data-verdict=\"holds\""), std::string::npos);

    // Plots: not drawn yet.
    EXPECT_NE(html.find("<p class=\"missing\">"), std::string::npos);
    EXPECT_NE(html.find("points_kept.png"), std::string::npos);
    EXPECT_NE(html.find("scripts/plot.py"), std::string::npos);

    // Failed runs: the error, escaped, and a link to the run's page.
    const std::string& failed_id = r.records[1].run_id;
    EXPECT_NE(html.find(pcb::html_escape(kError)), std::string::npos);
    EXPECT_EQ(html.find(kError), std::string::npos);
    const size_t failed = html.find("<section id=\"failed-runs\">");
    ASSERT_NE(failed, std::string::npos);
    EXPECT_NE(html.find("href=\"runs/" + failed_id + ".html\"", failed), std::string::npos);

    // Runs: a link per run, the varying axis as a column, the constant ones listed once, every
    // metric as a column, the filter and the count.
    for (const auto& rec : r.records)
        EXPECT_EQ(count_of(html, "href=\"runs/" + rec.run_id + ".html\""), rec.ok() ? 1u : 2u);
    EXPECT_NE(html.find("<table id=\"runs-table\">"), std::string::npos);
    EXPECT_NE(html.find("<th>filter</th>"), std::string::npos);
    EXPECT_NE(html.find("<th>chamfer_l1_avg</th><th>points_out</th>"), std::string::npos);
    EXPECT_NE(html.find("<ul class=\"constant-axes\">"), std::string::npos);
    EXPECT_NE(html.find("<li><b>dataset</b> = "), std::string::npos);
    EXPECT_EQ(html.find("<th>dataset</th>"), std::string::npos);
    EXPECT_NE(html.find("<input id=\"runs-filter\""), std::string::npos);
    EXPECT_NE(html.find("2 of 2 runs"), std::string::npos);
    EXPECT_NE(html.find("<tr class=\"bad\">"), std::string::npos);

    // Self-contained: no URL, no external resource; inline script and style only.
    expect_no_url(html, "index.html");
    EXPECT_EQ(html.find("<script src"), std::string::npos);
    EXPECT_EQ(html.find("<link"), std::string::npos);
    EXPECT_EQ(count_of(html, "<script>"), 1u);
    EXPECT_EQ(count_of(html, "<style>"), 1u);
}

TEST_F(HtmlReport, RunPagesHoldTheRecord) {
    const Report r = make_report();
    const std::string dir = path("out");
    write_report(dir, r);
    for (const auto& rec : r.records) {
        const std::string page = dir + "/report/runs/" + rec.run_id + ".html";
        ASSERT_TRUE(fs::is_regular_file(page)) << page;
        const std::string html = pcb::read_file(page);
        EXPECT_NE(html.find(kCspMeta), std::string::npos);
        EXPECT_NE(html.find("<code id=\"run-id\">" + rec.run_id + "</code>"), std::string::npos);
        EXPECT_NE(html.find("href=\"../index.html\""), std::string::npos);
        EXPECT_NE(html.find("<table class=\"axes\">"), std::string::npos);
        EXPECT_NE(html.find("<th scope=\"row\">chamfer_l1_avg</th>"), std::string::npos);
        EXPECT_NE(html.find("<th scope=\"row\">points_in</th><td data-number>50</td>"),
                  std::string::npos);                          // a count as an integer
        EXPECT_NE(html.find("test-host"), std::string::npos);  // provenance
        // The record's JSON, escaped.
        const std::string json = pcb::to_json(rec).dump(2);
        EXPECT_NE(html.find(pcb::html_escape(json)), std::string::npos);
        expect_no_url(html, page);
    }
    const std::string failed =
        pcb::read_file(dir + "/report/runs/" + r.records[1].run_id + ".html");
    EXPECT_NE(failed.find(pcb::html_escape(kError)), std::string::npos);
    EXPECT_EQ(failed.find(kError), std::string::npos);
    EXPECT_EQ(pcb::test::list_files(dir + "/report/runs").size(), 2u);

    // Pages of runs no longer there go; nothing else in the folder does.
    pcb::test::write_text(dir + "/report/runs/stale.html", "old");
    pcb::test::write_text(dir + "/report/runs/notes.txt", "mine");
    write_report(dir, r);
    EXPECT_FALSE(fs::exists(dir + "/report/runs/stale.html"));
    EXPECT_TRUE(fs::exists(dir + "/report/runs/notes.txt"));
}

TEST_F(HtmlReport, EmbedsDrawnPlotsAsDataUrls) {
    Report r = make_report();
    const std::string dir = path("out");
    fs::create_directories(dir);
    pcb::test::write_text(dir + "/points_kept.png", kTinyPng);
    r.plots[0].skipped.push_back("panel '': y <undefined> & more");
    write_report(dir, r);
    const std::string html = pcb::read_file(dir + "/report/index.html");
    EXPECT_NE(html.find("<img class=\"plot\" alt=\"Points kept\" src=\"data:image/png;base64," +
                        pcb::base64_encode(kTinyPng) + "\">"),
              std::string::npos);
    EXPECT_EQ(html.find("<p class=\"missing\">"), std::string::npos);
    EXPECT_NE(html.find("<li>panel &#39;&#39;: y &lt;undefined&gt; &amp; more</li>"),
              std::string::npos);
}

TEST_F(HtmlReport, Base64) {
    EXPECT_EQ(pcb::base64_encode(""), "");
    EXPECT_EQ(pcb::base64_encode("f"), "Zg==");
    EXPECT_EQ(pcb::base64_encode("fo"), "Zm8=");
    EXPECT_EQ(pcb::base64_encode("foo"), "Zm9v");
    EXPECT_EQ(pcb::base64_encode("foob"), "Zm9vYg==");
    EXPECT_EQ(pcb::base64_encode("fooba"), "Zm9vYmE=");
    EXPECT_EQ(pcb::base64_encode("foobar"), "Zm9vYmFy");
    EXPECT_EQ(pcb::base64_encode(std::string("\xff\xfe\x00", 3)), "//4A");
    EXPECT_EQ(pcb::run_page_name("ab12-cd"), "ab12-cd.html");
    EXPECT_EQ(pcb::run_page_name("../x y"), "_.._x_y.html");
}

TEST_F(HtmlReport, NoClaimsNoFailures) {
    ojson m = ojson::parse(kManifest);
    m.erase("claims");
    m.erase("plots");
    Report r{pcb::make_plan(m, "m.json"), {}, {}, {}, {}};
    r.records = make_report().records;
    r.records[1].status = "ok";
    r.records[1].error.reset();
    r.tables = pcb::build_tables(r.plan, r.records);
    const std::string dir = path("out");
    write_report(dir, r);
    const std::string html = pcb::read_file(dir + "/report/index.html");
    EXPECT_NE(html.find("<p>no claims declared</p>"), std::string::npos);
    EXPECT_NE(html.find("<p>no plots declared</p>"), std::string::npos);
    const size_t failed = html.find("<section id=\"failed-runs\">");
    ASSERT_NE(failed, std::string::npos);
    EXPECT_EQ(html.find("<p>none</p>", failed), html.find("</h2>", failed) + 6);
}

TEST_F(HtmlReport, LargeFoldersKeepTheIndexSmall) {
    const Report base = make_report();
    std::vector<pcb::RunRecord> records;
    const size_t n = pcb::kMaxIndexRuns + 37;
    for (size_t i = 0; i < n; ++i) {
        pcb::RunRecord rec = base.records[i % 2];
        rec.run_id = "run" + std::to_string(100000 + i);
        rec.index = i;
        rec.axes["dataset.points"] = static_cast<int>(i);
        rec.metrics.set("chamfer_l1_avg", 0.001 * static_cast<double>(i));
        if (!rec.ok()) rec.error = std::string(5000, 'e');  // long errors are cut in the index
        records.push_back(rec);
    }
    const std::string dir = path("out");
    pcb::write_html_report(dir, base.plan, records, base.tables, base.claims, base.plots);
    const std::string html = pcb::read_file(dir + "/report/index.html");
    EXPECT_LT(html.size(), 4u << 20);
    EXPECT_NE(html.find("id=\"runs-truncated\""), std::string::npos);
    const std::string k = std::to_string(pcb::kMaxIndexRuns);
    EXPECT_NE(html.find("the first " + k + " of " + std::to_string(n) + " runs"),
              std::string::npos);
    EXPECT_NE(html.find(k + " of " + k + " runs"), std::string::npos);
    EXPECT_NE(html.find(">run" + std::to_string(100000 + pcb::kMaxIndexRuns - 1) + "</a>"),
              std::string::npos);
    EXPECT_EQ(html.find(">run" + std::to_string(100000 + pcb::kMaxIndexRuns) + "</a>"),
              std::string::npos);
    EXPECT_NE(html.find("<th>dataset.points</th>"), std::string::npos);
    EXPECT_EQ(html.find(std::string(1000, 'e')), std::string::npos);
    EXPECT_EQ(pcb::test::list_files(dir + "/report/runs").size(), n);  // every run has its page
}

TEST_F(HtmlReport, ReportsIndex) {
    const std::string reports = path("reports");
    fs::create_directories(reports + "/b_study");
    fs::create_directories(reports + "/a study");
    fs::create_directories(reports + "/no_report");
    pcb::test::write_text(reports + "/b_study/index.html", "<html></html>");
    pcb::test::write_text(reports + "/a study/index.html", "<html></html>");
    pcb::test::write_text(reports + "/a study/README.md", "\nSome text\n## Alpha <study>\nmore\n");
    pcb::test::write_text(reports + "/no_report/README.md", "# Never listed\n");
    pcb::write_reports_index(reports);
    const std::string html = pcb::read_file(reports + "/index.html");
    EXPECT_NE(html.find(kCspMeta), std::string::npos);
    const size_t a =
        html.find("<a href=\"a%20study/index.html\">a study</a> — Alpha &lt;study&gt;");
    const size_t b = html.find("<a href=\"b_study/index.html\">b_study</a></li>");
    EXPECT_NE(a, std::string::npos);
    EXPECT_NE(b, std::string::npos);
    EXPECT_LT(a, b);
    EXPECT_EQ(html.find("no_report"), std::string::npos);
    EXPECT_EQ(html.find("Never listed"), std::string::npos);
    expect_no_url(html, "reports index");
}

// --- headless Chromium ----------------------------------------------------------------------

const char* kChromium = "/usr/bin/chromium";

// Chromium, at most 60 s, with no profile, extension, sync or update of its own.
pcb::test::CommandResult chromium(const std::string& tmp, const std::vector<std::string>& extra,
                                  const std::string& url) {
    std::vector<std::string> args = {"/usr/bin/timeout",
                                     "-k",
                                     "10",
                                     "60",
                                     kChromium,
                                     "--headless=new",
                                     "--no-sandbox",
                                     "--disable-gpu",
                                     "--disable-background-networking",
                                     "--disable-component-update",
                                     "--disable-sync",
                                     "--disable-default-apps",
                                     "--no-first-run",
                                     "--disable-extensions",
                                     "--metrics-recording-only",
                                     "--disable-dev-shm-usage",
                                     "--user-data-dir=" + tmp + "/profile"};
    args.insert(args.end(), extra.begin(), extra.end());
    args.push_back(url);
    return pcb::test::run_command(args);
}

void collect_urls(const nlohmann::json& j, std::vector<std::string>& out) {
    if (j.is_object()) {
        for (const auto& [k, v] : j.items()) {
            if (k == "url" && v.is_string())
                out.push_back(v.get<std::string>());
            else
                collect_urls(v, out);
        }
    } else if (j.is_array()) {
        for (const auto& v : j) collect_urls(v, out);
    }
}

bool is_local_url(const std::string& u) {
    for (const char* p : {"file://", "data:", "about:", "chrome://", "chrome-untrusted://",
                          "devtools://", "blob:file://", "blob:null/"})
        if (u.rfind(p, 0) == 0) return true;
    return false;
}

struct NetLogCheck {
    size_t events = 0;
    std::vector<std::string> page_urls;     // requested on behalf of a document, not local
    std::vector<std::string> browser_urls;  // the browser's own (initiator "not an origin")
};

// The URLs in a Chromium net log (JSON, possibly cut off at the end: then read event by event,
// one a line, and failing that by a text search for every "url"). The browser's own requests
// (component updates, network time, account checks: initiator "not an origin", started by no
// document) are listed apart; every other URL must be local.
NetLogCheck check_net_log(const std::string& text) {
    NetLogCheck c;
    std::vector<nlohmann::json> events;
    try {
        const auto j = nlohmann::json::parse(text);
        if (j.contains("events")) events = j["events"].get<std::vector<nlohmann::json>>();
    } catch (const std::exception&) {
        std::istringstream in(text);
        std::string line;
        while (std::getline(in, line)) {
            while (!line.empty() &&
                   (line.back() == ',' || std::isspace(static_cast<unsigned char>(line.back()))))
                line.pop_back();
            if (line.empty() || line[0] != '{' || line.rfind("{\"constants\"", 0) == 0) continue;
            try {
                events.push_back(nlohmann::json::parse(line));
            } catch (const std::exception&) {
            }
        }
    }
    c.events = events.size();
    if (events.empty()) {  // not readable as events: every "url" counts
        static const std::regex url_re("\"url\"\\s*:\\s*\"([^\"]*)\"");
        for (std::sregex_iterator it(text.begin(), text.end(), url_re), end; it != end; ++it)
            if (!is_local_url((*it)[1].str())) c.page_urls.push_back((*it)[1].str());
        return c;
    }
    std::map<int64_t, std::vector<std::string>> urls_of;
    std::set<int64_t> browser_sources;
    for (const auto& e : events) {
        const int64_t id = e.contains("source") ? e["source"].value("id", int64_t(-1)) : -1;
        std::vector<std::string> urls;
        collect_urls(e, urls);
        auto& all = urls_of[id];
        all.insert(all.end(), urls.begin(), urls.end());
        if (e.contains("params") && e["params"].is_object() &&
            e["params"].value("initiator", std::string()) == "not an origin")
            browser_sources.insert(id);
    }
    std::set<std::string> browser;
    for (const auto id : browser_sources)
        for (const auto& u : urls_of[id]) browser.insert(u);
    c.browser_urls.assign(browser.begin(), browser.end());
    std::set<std::string> page;
    for (const auto& [id, urls] : urls_of)
        for (const auto& u : urls)
            if (!is_local_url(u) && !browser.count(u)) page.insert(u);
    c.page_urls.assign(page.begin(), page.end());
    return c;
}

TEST_F(HtmlReport, NetLogCheckReadsCutLogs) {
    // Chromium's layout: constants on the first line, then one event a line; cut off mid-event.
    const std::string log =
        "{\"constants\":{\"x\":1},\n\"events\": [\n"
        "{\"params\":{\"initiator\":\"not an origin\",\"url\":\"https://update.example/u\"},"
        "\"source\":{\"id\":3}},\n"
        "{\"params\":{\"url\":\"https://update.example/u\"},\"source\":{\"id\":4}},\n"
        "{\"params\":{\"initiator\":\"null\",\"url\":\"http://cdn.example/x.js\"},"
        "\"source\":{\"id\":7}},\n"
        "{\"params\":{\"url\":\"file:///tmp/a.html\"},\"source\":{\"id\":8}},\n"
        "{\"params\":{\"initiator\":\"null\",\"url\":\"https://cut.exa";
    const NetLogCheck c = check_net_log(log);
    EXPECT_EQ(c.events, 4u);
    EXPECT_EQ(c.page_urls, std::vector<std::string>{"http://cdn.example/x.js"});
    EXPECT_EQ(c.browser_urls, std::vector<std::string>{"https://update.example/u"});
    // Not readable as events at all: every URL that is not local counts.
    const NetLogCheck t =
        check_net_log("garbage \"url\": \"https://a.example/\", \"url\":\"data:x\"");
    EXPECT_EQ(t.page_urls, std::vector<std::string>{"https://a.example/"});
}

TEST_F(HtmlReport, ChromiumRendersItOffline) {
    ASSERT_TRUE(fs::exists(kChromium))
        << kChromium << " is missing: run scripts/setup (it installs the Debian package chromium, "
        << "the headless browser of this test)";
    const Report r = make_report();
    const std::string tmp = fs::absolute(path("out")).string();
    fs::create_directories(tmp);
    pcb::test::write_text(tmp + "/points_kept.png", kTinyPng);
    write_report(tmp, r);
    const std::string index = "file://" + tmp + "/report/index.html";

    // The DOM after the inline script ran, opened filtered to the failed run.
    const std::string failed_id = r.records[1].run_id;
    const auto dump = chromium(
        tmp, {"--log-net-log=" + tmp + "/net.json", "--net-log-capture-mode=Default", "--dump-dom"},
        index + "#filter=" + failed_id);
    ASSERT_EQ(dump.status, 0) << dump.err;
    const std::string& dom = dump.out;
    EXPECT_NE(dom.find("<table id=\"runs-table\">"), std::string::npos) << dom.substr(0, 2000);
    EXPECT_NE(dom.find("<input id=\"runs-filter\""), std::string::npos);
    EXPECT_NE(dom.find("data-verdict=\"holds\""), std::string::npos);
    EXPECT_NE(dom.find("<li class=\"claim holds\""), std::string::npos);
    const pcb::Table& t = r.tables[0];
    for (size_t row = 0; row < t.rows.size(); ++row) {
        const std::string cell = pcb::cell_text(t.cell(row, 0, 0), t.spec->values[0], "—");
        EXPECT_NE(dom.find(">" + pcb::html_escape(cell) + "</td>"), std::string::npos) << cell;
    }
    EXPECT_NE(dom.find("src=\"data:image/png;base64,"), std::string::npos);
    // The script ran (the content security policy lets inline script run) and filtered: one
    // row shown, the other hidden.
    EXPECT_NE(dom.find("<span id=\"runs-count\">1 of 2 runs</span>"), std::string::npos);
    EXPECT_EQ(count_of(dom, "<tr hidden=\"\">") + count_of(dom, "<tr class=\"bad\" hidden=\"\">"),
              1u);

    // The browser requested nothing but local files for the page.
    ASSERT_TRUE(fs::exists(tmp + "/net.json"));
    const NetLogCheck net = check_net_log(pcb::read_file(tmp + "/net.json"));
    EXPECT_GT(net.events, 0u);
    EXPECT_TRUE(net.page_urls.empty()) << "the report requested " << net.page_urls.size()
                                       << " URL(s), the first: " << net.page_urls[0];
    if (!net.browser_urls.empty())
        std::cout << "(not the page's: " << net.browser_urls.size()
                  << " request(s) of chromium's own, e.g. its update check)\n";

    // The net log check catches a page that loads something from outside.
    pcb::test::write_text(tmp + "/leak.html",
                          "<!DOCTYPE html><html><body><img src=\"http://127.0.0.1:9/x.png\">"
                          "<link rel=\"stylesheet\" href=\"https://example.invalid/a.css\">"
                          "</body></html>");
    const auto leak = chromium(
        tmp,
        {"--log-net-log=" + tmp + "/leak.json", "--net-log-capture-mode=Default", "--dump-dom"},
        "file://" + tmp + "/leak.html");
    ASSERT_EQ(leak.status, 0) << leak.err;
    const NetLogCheck leaked = check_net_log(pcb::read_file(tmp + "/leak.json"));
    const std::set<std::string> got(leaked.page_urls.begin(), leaked.page_urls.end());
    EXPECT_TRUE(got.count("http://127.0.0.1:9/x.png")) << leaked.page_urls.size();
    EXPECT_TRUE(got.count("https://example.invalid/a.css")) << leaked.page_urls.size();

    // A screenshot of the page.
    const auto shot =
        chromium(tmp, {"--screenshot=" + tmp + "/shot.png", "--window-size=1280,2000"}, index);
    ASSERT_EQ(shot.status, 0) << shot.err;
    ASSERT_TRUE(fs::exists(tmp + "/shot.png")) << shot.output;
    const std::string png = pcb::read_file(tmp + "/shot.png");
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    EXPECT_GT(png.size(), 10000u);
}

}  // namespace
