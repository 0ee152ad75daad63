// libFuzzer target: what cloud_folder reads besides the clouds (datasets/loaders.hpp): its
// comma-separated file patterns, the matching of file names against them, and a poses file whose
// lines are matched to the files by order or by name. Input: line 1 = the `pattern` parameter,
// line 2 = the folder's file names (space-separated), the rest = the poses file.
#include <algorithm>
#include <sstream>
#include <string>
#include <vector>

#include "datasets/loaders.hpp"
#include "fuzz_util.hpp"

using namespace pcb;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    std::istringstream in(text);
    std::string pattern_line, names_line;
    std::getline(in, pattern_line);
    std::getline(in, names_line);
    const std::string rest = text.substr(std::min(text.size(), static_cast<size_t>(in.tellg())));
    const std::vector<std::string> patterns = split_list(pattern_line);
    std::vector<std::string> files;
    std::istringstream names(names_line);
    for (std::string n; names >> n;)
        for (const auto& p : patterns)
            if (glob_match(p, n)) {
                files.push_back(n);
                break;
            }
    std::sort(files.begin(), files.end());
    files.erase(std::unique(files.begin(), files.end()), files.end());
    const std::string path =
        fuzz::write_input(reinterpret_cast<const uint8_t*>(rest.data()), rest.size(), "poses.txt");
    fuzz::expect_value_or_error([&] {
        const std::vector<PoseLine> lines = read_poses_file(path);
        poses_for_files(lines, path, files, "/fuzz");
    });
    std::remove(path.c_str());
    return 0;
}
