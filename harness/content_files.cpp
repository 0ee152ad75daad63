#include "harness/content_files.hpp"

#include <filesystem>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/hash.hpp"
#include "core/memo.hpp"
#include "core/model_path.hpp"

namespace pcb {

namespace fs = std::filesystem;

std::vector<std::string> command_words(const std::string& command) {
    std::vector<std::string> words;
    std::string word;
    bool in_word = false, placeholder = false, written = false;
    bool after_redirect = false;  // the next word follows '>': a file the command writes
    char quote = 0;
    auto begin_word = [&] {
        if (!in_word) in_word = true, written = after_redirect, after_redirect = false;
    };
    auto end_word = [&] {
        if (in_word && !placeholder && !written && !word.empty()) {
            const size_t eq = word.find('=');
            words.push_back(word.rfind("-", 0) == 0 && eq != std::string::npos ? word.substr(eq + 1)
                                                                               : word);
        }
        word.clear(), in_word = placeholder = written = false;
    };
    for (const char c : command) {
        if (quote) {
            if (c == quote)
                quote = 0;
            else
                word += c;
            continue;
        }
        if (c == '\'' || c == '"') {
            begin_word();
            quote = c;
        } else if (c == '>') {
            if (in_word && !word.empty() &&
                word.find_first_not_of("0123456789") == std::string::npos)
                word.clear(), in_word = false;  // a file descriptor: 2>&1
            end_word();
            after_redirect = true;
        } else if (c == ' ' || c == '\t' || c == '\n' || c == ';' || c == '|' || c == '&' ||
                   c == '<' || c == '(' || c == ')') {
            end_word();
        } else {
            begin_word();
            if (c == '{' || c == '}' || c == '$' || c == '*' || c == '?') placeholder = true;
            word += c;
        }
    }
    end_word();
    return words;
}

namespace {

// SHA-256 of a file, kept per (path, size, mtime): a plan names the same script in every run.
std::string file_sha256(const fs::path& path) {
    static Memo<std::string, std::string> known(256);
    std::error_code ec;
    const std::string key =
        fs::absolute(path).string() + "|" + std::to_string(fs::file_size(path, ec)) + "|" +
        std::to_string(fs::last_write_time(path, ec).time_since_epoch().count());
    return *known.get(key, [&] { return sha256_hex(read_file(path.string())); });
}

bool regular_file(const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec);
}

}  // namespace

json named_file_hashes(const std::vector<ParamSpec>& specs, const Params& params,
                       const PlanOrigin& origin, const std::string& where) {
    const std::string& manifest_dir = origin.manifest_dir;
    auto at_work = [&](const std::string& w) {
        const fs::path p(w);
        return p.is_relative() && !origin.work_dir.empty() ? fs::path(origin.work_dir) / p : p;
    };
    json files = json::object();
    for (const auto& spec : specs) {
        if (spec.content == ParamContent::none || !params.values().contains(spec.name)) continue;
        const std::string value = params.str(spec.name);
        if (spec.content == ParamContent::model) {
            // The runtime's own resolution (PCB_MODELS_DIR, else the repository's models/), so
            // the hash is that of the file the run loads. Keyed by the value as written: the run
            // id is the same on every machine with the same model. A model that is not there
            // (yet) names no file: its run fails, naming the path it tried.
            if (value.empty()) continue;
            std::string path;
            try {
                path = resolve_model_path(value);
            } catch (const Error&) {
                continue;  // relative without a models folder: the run fails and says so
            }
            if (regular_file(path)) files[value] = file_sha256(path);
            continue;
        }
        if (spec.content == ParamContent::command) {
            const std::string repo = repository_root();
            for (const auto& w : command_words(value)) {
                const fs::path p = at_work(w);
                if (!regular_file(p)) continue;
                if ((!repo.empty() && is_inside(p.string(), repo)) ||
                    (!manifest_dir.empty() && is_inside(p.string(), manifest_dir)))
                    files[w] = file_sha256(p);
            }
            continue;
        }
        for (size_t start = 0; start <= value.size();) {
            const size_t comma = std::min(value.find(',', start), value.size());
            std::string entry = value.substr(start, comma - start);
            start = comma + 1;
            entry.erase(0, entry.find_first_not_of(" \t"));
            entry.erase(entry.find_last_not_of(" \t") + 1);
            if (entry.empty()) continue;
            fs::path p = at_work(entry);
            if (!regular_file(p) && fs::path(entry).is_relative() && !manifest_dir.empty())
                p = fs::path(manifest_dir) / entry;
            if (!regular_file(p))
                throw ManifestError(where + "/" + spec.name + ": '" + entry +
                                    "' is not a file (paths are relative to the working "
                                    "directory, else to the manifest's folder " +
                                    (manifest_dir.empty() ? std::string("(none)") : manifest_dir) +
                                    ")");
            files[entry] = file_sha256(p);
        }
    }
    return files;
}

}  // namespace pcb
