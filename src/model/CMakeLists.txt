# interp_model: LLaMA config, checkpoint views (safetensors and GGUF), tokenizer, synthetic checkpoints, the forward
# engine and its FFN hook, OpenVLA's action tokens (core).
add_library(interp_model STATIC
  config.cpp
  checkpoint.cpp
  gguf-model.cpp
  tokenizer.cpp
  synth.cpp
  synth-corpus.cpp
  engine.cpp
  norm.cpp
  neuron-id.cpp
  ffn-hook.cpp
  generate.cpp
  actions.cpp
  vocab-train.cpp)
target_link_libraries(interp_model PUBLIC interp_core PRIVATE PkgConfig::SENTENCEPIECE ${BLAS_LIBRARIES} Eigen3::Eigen)
