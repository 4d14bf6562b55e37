// llama.cpp's own logits for a GGUF file and a list of token ids, through its C API (libllama
// from the npm package tests/llamacpp/fetch.sh brings): the reference interp's GGUF reading and
// writing are checked against. Loaded with dlopen, so the test build needs no llama.cpp headers:
// the parameter structs are taken from llama.cpp's *_default_params and handed back unchanged,
// as opaque blocks (larger than any release's struct; by value both ways, the System V ABI
// passes them in memory), and the batch is written in llama_batch's layout, which has been the
// same since 2023: {n_tokens, token, embd, pos, n_seq_id, seq_id, logits}.
//
//   usage: llamacpp_logits LIBDIR MODEL.gguf IDS OUT.f32 [CVEC.f32 N_EMBD]
// IDS comma-separated, BOS included. Writes every position's logits (T × vocabulary, f32
// little-endian) to OUT. With CVEC.f32 (raw f32, N_EMBD per layer from layer 1 on, as
// llama_set_adapter_cvec takes it) the control vector is applied to every layer it covers.
// Exit 1 on failure.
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
        std::fprintf(stderr, "llamacpp_logits: %s has no %s\n", "libllama", name);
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

}  // namespace

int main(int argc, char** argv) {
    if (argc != 5 && argc != 7) {
        std::fprintf(stderr, "usage: llamacpp_logits LIBDIR MODEL.gguf IDS OUT.f32 [CVEC.f32 N_EMBD]\n");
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
    if (argc == 7) {
        auto set_cvec = reinterpret_cast<int32_t (*)(void*, const float*, size_t, int32_t, int32_t, int32_t)>(
            need(llama, "llama_set_adapter_cvec"));
        std::FILE* f = std::fopen(argv[5], "rb");
        if (!f) return 1;
        std::vector<float> cvec;
        float x;
        while (std::fread(&x, sizeof x, 1, f) == 1) cvec.push_back(x);
        std::fclose(f);
        const int32_t n_embd = std::atoi(argv[6]), layers = static_cast<int32_t>(cvec.size()) / n_embd;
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
