#include "src/core/provenance.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <mutex>

namespace interp::core::build_info {
extern const char* const version;
extern const char* const commit;
extern const char* const tree;
}  // namespace interp::core::build_info

namespace interp::inline core {

namespace {

// The fields of /proc/cpuinfo's first processor ("model name", "cpu family", ...), read once.
std::map<std::string, std::string> cpuinfo_fields() {
    std::map<std::string, std::string> fields;
    std::FILE* f = std::fopen("/proc/cpuinfo", "r");
    if (!f) return fields;
    auto trim = [](std::string t) {
        while (!t.empty() && (t.front() == ' ' || t.front() == '\t')) t.erase(t.begin());
        while (!t.empty() && (t.back() == '\n' || t.back() == ' ' || t.back() == '\t')) t.pop_back();
        return t;
    };
    char line[512];
    while (std::fgets(line, sizeof line, f)) {
        if (line[0] == '\n' && !fields.empty()) break;  // the blank line after the first processor
        const char* colon = std::strchr(line, ':');
        if (!colon) continue;  // the rest of a line longer than the buffer (flags)
        fields.emplace(trim(std::string(line, static_cast<size_t>(colon - line))), trim(colon + 1));
    }
    std::fclose(f);
    return fields;
}

// The microarchitecture AMD's family and model numbers stand for (a virtual machine often names
// the CPU only "AMD EPYC"), or "" where the table does not know them.
std::string amd_microarchitecture(int family, int model) {
    if (family == 0x17) return model >= 0x30 ? "Zen 2" : "Zen / Zen+";
    if (family == 0x19) {
        if (model <= 0x0f || (model >= 0x20 && model <= 0x5f)) return "Zen 3";
        if ((model >= 0x10 && model <= 0x1f) || (model >= 0x60 && model <= 0x7f) || (model >= 0xa0 && model <= 0xaf)) return "Zen 4";
    }
    if (family == 0x1a) return "Zen 5";
    return "";
}

// The features interp's kernels choose by (src/core/gemm-bf16.h; -march=native builds).
std::vector<std::string> cpu_features() {
    std::vector<std::string> out;
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx2")) out.push_back("avx2");
    if (__builtin_cpu_supports("fma")) out.push_back("fma");
    if (__builtin_cpu_supports("avx512f")) out.push_back("avx512f");
    if (__builtin_cpu_supports("avx512bw")) out.push_back("avx512bw");
    if (__builtin_cpu_supports("avx512bf16")) out.push_back("avx512_bf16");
    return out;
}

std::mutex& notes_mutex() {
    static std::mutex m;
    return m;
}

template <typename T>
void take(const nlohmann::json& obj, const char* key, T& into) {
    if (!obj.is_object()) return;
    const auto it = obj.find(key);
    if (it == obj.end()) return;
    try {
        into = it->get<T>();
    } catch (const nlohmann::json::exception&) {
        // A field of another type is one this reader does not know: ignored, as unknown keys are.
    }
}

const nlohmann::json& member(const nlohmann::json& obj, const char* key) {
    static const nlohmann::json none;
    if (!obj.is_object()) return none;
    const auto it = obj.find(key);
    return it == obj.end() ? none : *it;
}

// "a.b" -> value, for every string, number or boolean inside `j` (arrays as their JSON text).
void flatten(const nlohmann::ordered_json& j, const std::string& prefix, std::map<std::string, std::string>& out) {
    if (j.is_object()) {
        for (const auto& [k, v] : j.items()) flatten(v, prefix.empty() ? k : prefix + "." + k, out);
    } else {
        out[prefix] = j.is_string() ? j.get<std::string>() : j.dump();
    }
}

}  // namespace

std::string utc_now_iso8601() {
    const std::time_t now = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&now, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return buf;
}

std::string cpu_name() {
    const std::map<std::string, std::string> info = cpuinfo_fields();
    auto field = [&](const char* key) {
        const auto it = info.find(key);
        return it == info.end() ? std::string() : it->second;
    };
    std::string name = field("model name");
    if (name.empty()) return "unknown CPU";
    const std::string family = field("cpu family"), model = field("model");
    if (family.empty() || model.empty()) return name;
    name += " (family " + family + " model " + model;
    if (field("vendor_id") == "AuthenticAMD") {
        const std::string arch = amd_microarchitecture(std::atoi(family.c_str()), std::atoi(model.c_str()));
        if (!arch.empty()) name += ": " + arch;
    }
    return name + ")";
}

Provenance& this_run() {
    static Provenance p = [] {
        Provenance r;
        r.version = build_info::version;
        r.commit = build_info::commit;
        r.tree = build_info::tree;
        r.date = utc_now_iso8601();
        r.cpu = cpu_name();
        r.cpu_features = cpu_features();
        return r;
    }();
    return p;
}

void provenance_note_kernel(const std::string& what, const std::string& kernel) {
    std::lock_guard<std::mutex> lock(notes_mutex());
    this_run().kernels[what] = kernel;
}

void provenance_note_renderer(const std::string& renderer) {
    std::lock_guard<std::mutex> lock(notes_mutex());
    this_run().renderer = renderer;
}

nlohmann::ordered_json provenance_json(const Provenance& p) {
    std::lock_guard<std::mutex> lock(notes_mutex());
    nlohmann::ordered_json out = {{"interp", {{"version", p.version}, {"commit", p.commit}, {"tree", p.tree}}},
                                  {"command", p.command},
                                  {"date", p.date},
                                  {"host", {{"cpu", p.cpu}, {"features", p.cpu_features}, {"threads", p.threads}}}};
    if (p.cores > 0) out["host"]["cores"] = p.cores;  // left out where an older file did not record it
    out["host"]["ranks"] = p.ranks;
    nlohmann::ordered_json libraries = nlohmann::ordered_json::object(), kernels = nlohmann::ordered_json::object();
    for (const auto& [k, v] : p.libraries) libraries[k] = v;
    for (const auto& [k, v] : p.kernels) kernels[k] = v;
    out["libraries"] = std::move(libraries);
    out["kernels"] = std::move(kernels);
    if (!p.renderer.empty()) out["renderer"] = p.renderer;
    return out;
}

Provenance provenance_from_json(const nlohmann::json& j) {
    Provenance p;
    p.tree = "";
    const nlohmann::json& interp = member(j, "interp");
    take(interp, "version", p.version);
    take(interp, "commit", p.commit);
    take(interp, "tree", p.tree);
    take(j, "command", p.command);
    take(j, "date", p.date);
    const nlohmann::json& host = member(j, "host");
    take(host, "cpu", p.cpu);
    take(host, "features", p.cpu_features);
    take(host, "threads", p.threads);
    take(host, "cores", p.cores);
    take(host, "ranks", p.ranks);
    take(j, "libraries", p.libraries);
    take(j, "kernels", p.kernels);
    take(j, "renderer", p.renderer);
    return p;
}

Provenance provenance_of(const nlohmann::json& file) { return provenance_from_json(member(file, "provenance")); }

bool provenance_empty(const Provenance& p) { return p.version.empty() && p.commit.empty() && p.date.empty(); }

std::map<std::string, std::string> provenance_fields(const Provenance& p) {
    std::map<std::string, std::string> out;
    flatten(provenance_json(p), "", out);
    return out;
}

std::vector<ProvenanceDifference> provenance_differences(const Provenance& a, const Provenance& b) {
    std::map<std::string, std::string> fa = provenance_fields(a);
    const std::map<std::string, std::string> fb = provenance_fields(b);
    for (const auto& [k, v] : fb) fa.try_emplace(k, "");
    std::vector<ProvenanceDifference> out;
    for (const auto& [k, v] : fa) {
        if (k == "date" || k == "command") continue;
        const auto it = fb.find(k);
        const std::string other = it == fb.end() ? "" : it->second;
        if (v != other) out.push_back({k, v, other});
    }
    return out;
}

std::string provenance_summary(const Provenance& p) {
    if (provenance_empty(p)) return "made before interp recorded provenance";
    std::string s = "interp " + (p.version.empty() ? std::string("?") : p.version);
    s += " (" + (p.commit.empty() ? std::string("commit unknown") : p.commit.substr(0, 12)) + (p.tree.empty() ? "" : ", " + p.tree) + ")";
    if (!p.cpu.empty()) s += " on " + p.cpu;
    if (p.threads > 0) s += ", " + std::to_string(p.threads) + (p.threads == 1 ? " thread" : " threads");
    if (p.cores > 0) s += (p.threads > 0 ? " on " : ", ") + std::to_string(p.cores) + (p.cores == 1 ? " core" : " cores");
    if (p.ranks > 1) s += " × " + std::to_string(p.ranks) + " ranks";
    for (const auto& [what, kernel] : p.kernels) s += ", " + what + " kernel " + kernel;
    if (!p.date.empty()) s += ", " + p.date.substr(0, 10);
    return s;
}

}  // namespace interp::core
