# native/core: one static library per layer folder, each listing its sources. Headers are
# included by their layer's path ("base/error.h", "model/model.h"), a name that no system or
# third-party header has. A layer's PUBLIC include directory holds only its own folder (a
# build-tree folder with one link, LAYER -> native/core/LAYER), and it sees lower layers only
# through the libraries it links, so an include of a higher layer (or of a layer it does not
# link) does not compile. Layers, lowest first:
#
#   base      error.h, aligned.h, output_path.h (header only)
#   audio     WAV reader, FFT, onset envelope, beat tracker, beat grid,
#             beat-time files                                           -> base
#   motion    rotation, skeleton, Clip, retargeting, mirroring, floor,
#             foot contact                                              -> base
#   mapping   the mapping engine: bone names, rig-family profiles, BVH
#             conventions, structure (hierarchy, rest pose), the map    -> motion
#   bvh       BVH reader, writer, BVH -> Clip (through the engine)      -> mapping
#   tokens    tokenizer spec, channel transform, tokenizer, text form,
#             quantization report, range fitting, condition labels,
#             controlled channels, control keys                         -> motion
#   kernels   matrix products, attention (OpenMP, SIMD)                 -> base
#   model     configs, safetensors, model file, block stack, GPT and
#             frame-level networks, mixture, Model                      -> tokens, kernels
#   generate  context window, sampler, generation, scoring, contact step -> model
#
# dancelm_core links them all: native/python, native/cli, tests/native and tests/fuzz link
# that one name.

# dancelm_layer_includes(LAYER VAR): VAR = the layer's include directory, a folder of the
# build tree that holds one symbolic link, LAYER, to native/core/LAYER.
function(dancelm_layer_includes layer var)
  set(root ${CMAKE_CURRENT_BINARY_DIR}/include/${layer})
  file(MAKE_DIRECTORY ${root})
  file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/${layer} ${root}/${layer} SYMBOLIC)
  set(${var} ${root} PARENT_SCOPE)
endfunction()

# dancelm_add_layer(LAYER SOURCES file... [PUBLIC target...] [PRIVATE target...])
# The static library dancelm_<LAYER> from <LAYER>/<file>...
function(dancelm_add_layer layer)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "" "" "SOURCES;PUBLIC;PRIVATE")
  list(TRANSFORM ARG_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/)
  add_library(dancelm_${layer} STATIC ${ARG_SOURCES})
  dancelm_layer_includes(${layer} includes)
  target_include_directories(dancelm_${layer} PUBLIC ${includes})
  target_link_libraries(dancelm_${layer} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE})
  target_compile_options(dancelm_${layer} PRIVATE ${DANCELM_WARNINGS})
endfunction()

add_library(dancelm_base INTERFACE)  # base/error.h, base/aligned.h, base/output_path.h
dancelm_layer_includes(base base_includes)
target_include_directories(dancelm_base INTERFACE ${base_includes})
# Release builds: the decoder's matrix-vector products are what the speed depends on; every
# target that links the core (the module, the CLI, the tests) is built the same way.
target_compile_options(dancelm_base INTERFACE $<$<CONFIG:Release>:-O3>)

dancelm_add_layer(motion
  SOURCES
    rotation.h rotation.cpp
    skeleton.h skeleton.cpp
    clip.h clip.cpp
    retarget.h retarget.cpp
    mirror.h mirror.cpp
    floor.h floor.cpp
    foot_contact.h foot_contact.cpp
  PUBLIC dancelm_base Eigen3::Eigen)

dancelm_add_layer(mapping
  SOURCES
    bone_names.h bone_names.cpp
    skeleton_conventions.h skeleton_conventions.cpp
    rig_profiles.h rig_profiles.cpp
    skeleton_structure.h skeleton_structure.cpp
    skeleton_map.h skeleton_map.cpp
    map_json.h map_json.cpp
  PUBLIC dancelm_motion
  PRIVATE nlohmann_json::nlohmann_json)

dancelm_add_layer(audio
  SOURCES
    wav_reader.h wav_reader.cpp
    fft.h fft.cpp
    onset_envelope.h onset_envelope.cpp
    beat_tracker.h beat_tracker.cpp
    beat_grid.h beat_grid.cpp
    beat_file.h beat_file.cpp
  PUBLIC dancelm_base)

dancelm_add_layer(bvh
  SOURCES
    bvh_reader.h bvh_reader.cpp
    bvh_writer.h bvh_writer.cpp
    bvh_conventions.h bvh_conventions.cpp
    bvh_clip.h bvh_clip.cpp
  PUBLIC dancelm_mapping)

dancelm_add_layer(tokens
  SOURCES
    tokenizer_spec.h tokenizer_spec.cpp
    channel_transform.h channel_transform.cpp
    tokenizer.h tokenizer.cpp
    text_alphabet.h text_alphabet.cpp
    text_form.h text_form.cpp
    quantization_report.h quantization_report.cpp
    range_fitting.h range_fitting.cpp
    condition_labels.h condition_labels.cpp
    controlled_channels.h controlled_channels.cpp
    control_keys.h control_keys.cpp
  PUBLIC dancelm_motion
  PRIVATE nlohmann_json::nlohmann_json)

dancelm_add_layer(kernels
  SOURCES
    kernels.h kernels_simd.h
    kernels.cpp kernels_attention.cpp kernels_linear.cpp kernels_mixture.cpp
  PUBLIC dancelm_base OpenMP::OpenMP_CXX)

dancelm_add_layer(model
  SOURCES
    model_config.h config_json.h model_config.cpp
    frame_config.h frame_config.cpp
    safetensors.h safetensors.cpp
    model_file.h model_file.cpp
    block_stack.h block_stack.cpp
    transformer.h transformer.cpp
    mixture.h mixture.cpp
    frame_model.h frame_model.cpp
    model.h model.cpp
  PUBLIC dancelm_tokens dancelm_kernels
  PRIVATE nlohmann_json::nlohmann_json)

dancelm_add_layer(generate
  SOURCES
    cancelled.h
    context_window.h context_window.cpp
    sampling_settings.h sampling_settings.cpp
    sampler.h sampler.cpp
    beat_inputs.h beat_inputs.cpp
    generate.h generate_internal.h generate.cpp generate_gpt.cpp generate_frame.cpp
    score.h score.cpp score_frame.cpp
    contact_step.h contact_step.cpp
    feet_on_floor.h feet_on_floor.cpp
  PUBLIC dancelm_model
  PRIVATE nlohmann_json::nlohmann_json)

add_library(dancelm_core INTERFACE)
target_link_libraries(dancelm_core INTERFACE dancelm_generate dancelm_bvh dancelm_audio)

if(DANCELM_SANITIZE OR DANCELM_BUILD_FUZZERS)
  # The matrix-product kernels are unrolled templates (#pragma GCC unroll) that clang at -O1
  # with UBSan takes over six minutes to compile (ASan alone: one); at -O0 they take ten
  # seconds with every check still on, and run fast enough for the suite.
  set_source_files_properties(kernels/kernels_linear.cpp PROPERTIES COMPILE_OPTIONS -O0)
endif()
