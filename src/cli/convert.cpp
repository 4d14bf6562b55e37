// interp convert: a Hugging Face checkpoint folder as a GGUF file llama.cpp loads; interp
// export-cvector: a neuron set as a llama.cpp control vector (model/gguf-model.h).
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "interp/neuron-hook.h"
#include "interp/neuron-set.h"
#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/core/error.h"
#include "src/core/provenance.h"
#include "src/model/checkpoint.h"
#include "src/model/gguf-model.h"
#include "src/vision/openvla-vision.h"

namespace interp::cli {

namespace {

// Both commands write llama.cpp's format; a name without .gguf is refused before any work.
void require_gguf_name(const char* command, const std::string& out) {
    if (std::filesystem::path(out).extension() != ".gguf") fail(command, ": --out ", out, ": give a file name ending in .gguf");
}

}  // namespace

void add_convert_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("convert", "Write a checkpoint folder as a GGUF file for llama.cpp (f32, f16, bf16, q8_0, q6_k or q4_k_m weights)");
    struct Options {
        std::string model, to = "gguf", type = "f16", out;
        bool quiet = false;
    };
    static Options o;
    cmd->add_option("model", o.model, "Checkpoint folder (config.json, safetensors, tokenizer.model), or a .gguf file to requantise")->required();
    cmd->add_option("--to", o.to, "Output format")->capture_default_str()->check(CLI::IsMember({"gguf"}));
    cmd->add_option("--type", o.type, "Weight type of the 2-D tensors (norms and biases stay f32; q4_k_m is llama.cpp's mixture)")
        ->capture_default_str()
        ->check(CLI::IsMember({"f32", "f16", "bf16", "q8_0", "q6_k", "q4_k_m"}));
    cmd->add_option("-o,--out", o.out, "The GGUF file to write")->required()->check(output_path(Output::file));
    cmd->add_flag("-q,--quiet", o.quiet, "No progress output");
    cmd->footer("\nThe tensors get llama.cpp's names (blk.N.ffn_down.weight, ...), the q and k rows llama.cpp's order, the\n"
                "vocabulary tokenizer.ggml.*; interp.source_fingerprint records the checkpoint's fingerprint, so a neuron set\n"
                "made on it applies to the GGUF. Every interp command that takes a model folder takes the .gguf file too.\n"
                "q4_k_m writes output.weight, and attn_v and ffn_down in the layers llama.cpp gives more bits, as Q6_K and the\n"
                "other weights as Q4_K. A weight whose rows are not whole blocks (256 elements for the k-quants, 32 for q8_0)\n"
                "falls back to q8_0, then f16, as llama.cpp's quantiser does. From a .gguf, the weights are dequantised and\n"
                "written again (a quantised source's error stays in them).\n"
                "\nExample:\n  interp convert models/minivla --type q8_0 --out minivla-q8_0.gguf\n");
    cmd->callback([] {
        require_gguf_name("convert", o.out);
        const model::Checkpoint ck(o.model);
        const int fell_back = model::checkpoint_write_gguf(ck, *model::gguf_file_type(o.type), o.out, provenance_json(this_run()).dump(), o.quiet);
        if (vision::has_vision(ck))
            std::printf("the vision towers and the projector are left out: llama.cpp's LLaMA reads the language model "
                        "(interp forward --image runs the whole of OpenVLA from the checkpoint)\n");
        if (fell_back > 0) std::printf("%d weights whose rows are not whole blocks of their type written q8_0 or f16 instead\n", fell_back);
        std::printf("wrote %s (%s, %.1f MB)\n", o.out.c_str(), o.type.c_str(), std::filesystem::file_size(o.out) / 1e6);
    });
}

void add_export_cvector_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("export-cvector", "Write a neuron set, in add mode at --alpha, as a llama.cpp control vector (GGUF)");
    struct Options {
        std::string set, model, out;
        float alpha = 0;
    };
    static Options o;
    cmd->add_option("--set", o.set, "The neuron set (interp.neuron_set/1)")->required();
    cmd->add_option("--alpha", o.alpha, "What each neuron's activation is raised by")->required();
    cmd->add_option("--model", o.model, "The checkpoint (folder or .gguf) whose value vectors are summed (default: the set's)");
    cmd->add_option("-o,--out", o.out, "The control vector to write (.gguf)")->required()->check(output_path(Output::file));
    cmd->footer("\nPer layer N, direction.N = alpha x the sum of the value vectors of the set's neurons in layer N: what\n"
                "`interp forward --set S --mode add --alpha A` adds to the residual stream. llama.cpp applies it with\n"
                "--control-vector steer.gguf (--control-vector-scaled steer.gguf 0.5 scales it). A control vector cannot\n"
                "express replace or scale mode (they depend on the activation at each position), and llama.cpp never\n"
                "applies direction.0: a set with layer-0 neurons is refused.\n"
                "\nExample:\n  interp export-cvector --set set.json --alpha 5 --out steer.gguf\n");
    cmd->callback([] {
        require_gguf_name("export-cvector", o.out);
        if (!std::isfinite(o.alpha)) usage_fail("--alpha", o.alpha, " is not a finite number");
        const NeuronSet set = neuron_set_read(o.set);
        const model::Checkpoint ck(o.model.empty() ? set.model.dir : o.model);
        const int layers = model::control_vector_write(ck, neuron_set_ids(set, o.set, ck), o.alpha, o.out, provenance_json(this_run()).dump());
        std::printf("wrote %s: %zu neurons at alpha %g in %d layers\n", o.out.c_str(), set.neurons.size(), o.alpha, layers);
    });
}

}  // namespace interp::cli
