#include "src/cli/openvla-options.h"

namespace interp::cli {

std::vector<CLI::Option*> add_openvla_options(CLI::App* cmd, vla::OpenVlaOptions& o, const std::string& when) {
    return {cmd->add_option("--unnorm-key", o.unnorm_key,
                            when + ": the norm_stats dataset that un-normalises its actions (default: the only one)"),
            cmd->add_flag("--center-crop", o.center_crop,
                          when + ": LIBERO's evaluation crop (area 0.9, resized back), for models trained with image augmentation"),
            cmd->add_option_function<std::string>(
                   "--activations", [&o](const std::string& name) { o.activations = *model::activations_from_name(name); },
                   when + ": f32 (products as exact as sgemm's), or bf16 (activations rounded to bf16 on the AVX512-BF16 "
                          "kernel, as the checkpoint's bf16 arithmetic does on a GPU: about twice as fast)")
                ->check(CLI::IsMember({"f32", "bf16"}))
                ->default_str("f32")};
}

bool openvla_options_given(const vla::OpenVlaOptions& o) {
    return !o.unnorm_key.empty() || o.center_crop || o.activations != model::Activations::f32;
}

}  // namespace interp::cli
