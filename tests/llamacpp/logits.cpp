// llama.cpp's own logits for a GGUF file and a list of token ids, through its C API (libllama
// from the npm package tests/llamacpp/fetch.sh brings): the reference interp's GGUF reading and
// writing are checked against. Loaded with dlopen, so the test build needs no llama.cpp headers:
// the parameter structs are taken from llama.cpp's *_default_params and handed back unchanged,
// as opaque blocks (larger than any release's struct; by value both ways, the System V ABI
// passes them in memory), and the batch is written in llama_batch's layout, which has been the
// same since 2023: {n_tokens, token, embd, pos, n_seq_id, seq_id, logits}.
//
//   usage: llamacpp_logits LIBDIR MODEL.gguf IDS OUT.f32 [CVEC.gguf]
// IDS comma-separated, BOS included. Writes every position's logits (T × vocabulary, f32
// little-endian) to OUT. With CVEC.gguf, a control vector file is read by ggml's own GGUF reader
// as llama.cpp's common loader reads it (general.architecture "controlvector", F32 tensors
// direction.N of n_embd for N ≥ 1) and applied with llama_set_adapter_cvec. Exit 1 on failure,
// with the reason on stderr.
#include <dlfcn.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

namespace {

struct Opaque {
    alignas(16) unsigned char bytes[1024];
};

struct Batch {  // llama_batch
    int32_t n_tokens;
    int32_t* token;
    float* embd;
    int32_t* pos;
    int32_t* n_seq_id;
    int32_t** seq_id;
    int8_t* logits;
};

void* need(void* lib, const char* name) {
    void* f = dlsym(lib, name);
    if (!f) {
        std::fprintf(stderr, "llamacpp_logits: llama.cpp's libraries export no %s\n", name);
        std::exit(1);
    }
    return f;
}

// DIR/NAME.so, or the versioned one the package ships (libllama.v0.9.0.so): "" if neither.
std::string library(const std::string& dir, const std::string& name) {
    if (std::filesystem::exists(dir + "/" + name + ".so")) return dir + "/" + name + ".so";
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        const std::string f = e.path().filename().string();
        if (f.rfind(name + ".v", 0) == 0 && f.size() > 3 && f.compare(f.size() - 3, 3, ".so") == 0) return e.path().string();
    }
    return "";
}

// ggml's GGUF reader and tensor accessors (gguf.h, ggml.h of the pinned release), from the
// libraries already loaded RTLD_GLOBAL.
struct GgufInitParams {
    bool no_alloc;
    void** ctx;
};

template <typename F>
F ggml_function(const char* name) {
    return reinterpret_cast<F>(need(RTLD_DEFAULT, name));
}

// A control vector file as llama.cpp's common_control_vector_load reads it: every tensor named
// direction.N (N ≥ 1, F32, n_embd elements) into data[(N - 1) * n_embd ...]. false, with the
// reason on stderr, for anything it would refuse.
bool control_vector_read(const char* path, int32_t n_embd, std::vector<float>& data) {
    auto init = ggml_function<void* (*)(const char*, GgufInitParams)>("gguf_init_from_file");
    auto find_key = ggml_function<int64_t (*)(const void*, const char*)>("gguf_find_key");
    auto get_str = ggml_function<const char* (*)(const void*, int64_t)>("gguf_get_val_str");
    auto n_tensors = ggml_function<int64_t (*)(const void*)>("gguf_get_n_tensors");
    auto tensor_name = ggml_function<const char* (*)(const void*, int64_t)>("gguf_get_tensor_name");
    auto get_tensor = ggml_function<void* (*)(void*, const char*)>("ggml_get_tensor");
    auto nelements = ggml_function<int64_t (*)(const void*)>("ggml_nelements");
    auto data_f32 = ggml_function<float* (*)(const void*)>("ggml_get_data_f32");
    void* tensors = nullptr;
    void* gguf = init(path, GgufInitParams{false, &tensors});
    if (!gguf) {
        std::fprintf(stderr, "llamacpp_logits: ggml's gguf_init_from_file could not read %s\n", path);
        return false;
    }
    const int64_t arch = find_key(gguf, "general.architecture");
    if (arch < 0 || std::strcmp(get_str(gguf, arch), "controlvector") != 0) {
        std::fprintf(stderr, "llamacpp_logits: %s is not a control vector\n", path);
        return false;
    }
    for (int64_t i = 0; i < n_tensors(gguf); ++i) {
        const char* name = tensor_name(gguf, i);
        int layer = -1;
        if (std::sscanf(name, "direction.%d", &layer) != 1 || layer < 1) {
            std::fprintf(stderr, "llamacpp_logits: %s: tensor '%s' is not direction.N for a layer N >= 1\n", path, name);
            return false;
        }
        const void* t = get_tensor(tensors, name);
        int32_t type;  // ggml_tensor's first field
        std::memcpy(&type, t, sizeof type);
        if (type != 0 || nelements(t) != n_embd) {
            std::fprintf(stderr, "llamacpp_logits: %s: tensor '%s' is not F32 of %d elements\n", path, name, n_embd);
            return false;
        }
        if (data.size() < static_cast<size_t>(layer) * n_embd) data.resize(static_cast<size_t>(layer) * n_embd, 0.0f);
        std::memcpy(data.data() + static_cast<size_t>(layer - 1) * n_embd, data_f32(t), n_embd * sizeof(float));
    }
    return !data.empty();
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 5 && argc != 6) {
        std::fprintf(stderr, "usage: llamacpp_logits LIBDIR MODEL.gguf IDS OUT.f32 [CVEC.gguf]\n");
        return 2;
    }
    const std::string dir = argv[1];
    void* ggml = dlopen(library(dir, "libggml").c_str(), RTLD_NOW | RTLD_GLOBAL);
    void* llama = dlopen(library(dir, "libllama").c_str(), RTLD_NOW | RTLD_GLOBAL);
    if (!ggml || !llama) {
        std::fprintf(stderr, "llamacpp_logits: %s\n", dlerror());
        return 1;
    }
    auto load_backends = reinterpret_cast<void (*)(const char*)>(need(ggml, "ggml_backend_load_all_from_path"));
    auto backend_init = reinterpret_cast<void (*)()>(need(llama, "llama_backend_init"));
    auto model_params = reinterpret_cast<Opaque (*)()>(need(llama, "llama_model_default_params"));
    auto load_model = reinterpret_cast<void* (*)(const char*, Opaque)>(need(llama, "llama_model_load_from_file"));
    auto context_params = reinterpret_cast<Opaque (*)()>(need(llama, "llama_context_default_params"));
    auto init_context = reinterpret_cast<void* (*)(void*, Opaque)>(need(llama, "llama_init_from_model"));
    auto decode = reinterpret_cast<int32_t (*)(void*, Batch)>(need(llama, "llama_decode"));
    auto logits_ith = reinterpret_cast<float* (*)(void*, int32_t)>(need(llama, "llama_get_logits_ith"));
    auto get_vocab = reinterpret_cast<const void* (*)(const void*)>(need(llama, "llama_model_get_vocab"));
    auto vocab_size = reinterpret_cast<int32_t (*)(const void*)>(need(llama, "llama_vocab_n_tokens"));

    load_backends(dir.c_str());
    backend_init();
    void* model = load_model(argv[2], model_params());
    if (!model) {
        std::fprintf(stderr, "llamacpp_logits: llama.cpp could not load %s\n", argv[2]);
        return 1;
    }
    // The reference computes as interp does, in f32 throughout: the KV cache in F32 (its default
    // is F16) and flash attention off (its CPU kernel rounds Q to F16). The fields' offsets are
    // those of the pinned release's llama_context_params, checked against their defaults first.
    Opaque cparams = context_params();
    const auto field = [&](size_t offset) -> int32_t& { return *reinterpret_cast<int32_t*>(cparams.bytes + offset); };
    constexpr size_t kFlashAttnType = 52, kTypeK = 104, kTypeV = 108;
    if (field(0) != 512 || field(kFlashAttnType) != -1 || field(kTypeK) != 1 || field(kTypeV) != 1) {
        std::fprintf(stderr, "llamacpp_logits: llama_context_params is not the pinned release's layout\n");
        return 1;
    }
    field(kFlashAttnType) = 0;           // LLAMA_FLASH_ATTN_TYPE_DISABLED
    field(kTypeK) = field(kTypeV) = 0;   // GGML_TYPE_F32
    void* ctx = init_context(model, cparams);
    if (!ctx) {
        std::fprintf(stderr, "llamacpp_logits: no context\n");
        return 1;
    }
    if (argc == 6) {
        const int32_t n_embd = reinterpret_cast<int32_t (*)(const void*)>(need(llama, "llama_model_n_embd"))(model);
        std::vector<float> cvec;
        if (!control_vector_read(argv[5], n_embd, cvec)) return 1;
        auto set_cvec = reinterpret_cast<int32_t (*)(void*, const float*, size_t, int32_t, int32_t, int32_t)>(
            need(llama, "llama_set_adapter_cvec"));
        const int32_t layers = static_cast<int32_t>(cvec.size()) / n_embd;
        if (set_cvec(ctx, cvec.data(), cvec.size(), n_embd, 1, layers) != 0) {
            std::fprintf(stderr, "llamacpp_logits: llama_set_adapter_cvec refused the control vector\n");
            return 1;
        }
    }
    std::vector<int32_t> ids;
    for (const char* p = argv[3]; *p;) {
        char* end = nullptr;
        ids.push_back(static_cast<int32_t>(std::strtol(p, &end, 10)));
        p = *end == ',' ? end + 1 : end;
    }
    const int32_t n = static_cast<int32_t>(ids.size());
    std::vector<int32_t> pos(n), n_seq(n, 1), seq0(1, 0);
    std::vector<int32_t*> seq(n, seq0.data());
    std::vector<int8_t> want(n, 1);
    for (int32_t i = 0; i < n; ++i) pos[i] = i;
    const Batch batch{n, ids.data(), nullptr, pos.data(), n_seq.data(), seq.data(), want.data()};
    if (decode(ctx, batch) != 0) {
        std::fprintf(stderr, "llamacpp_logits: llama_decode failed\n");
        return 1;
    }
    const int32_t vocab = vocab_size(get_vocab(model));
    std::FILE* out = std::fopen(argv[4], "wb");
    if (!out) return 1;
    for (int32_t i = 0; i < n; ++i) std::fwrite(logits_ith(ctx, i), sizeof(float), vocab, out);
    std::fclose(out);
    std::printf("%d positions, %d logits each\n", n, vocab);
    return 0;
}
