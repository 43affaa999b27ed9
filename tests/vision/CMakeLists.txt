forestpilot_test(vision_tests
  SOURCES
    layout_test.cpp
    windows_test.cpp
    cells_test.cpp
    radon_test.cpp
    structure_tensor_test.cpp
    laws_test.cpp
    flow_test.cpp
    feature_extractor_test.cpp
    simd_test.cpp
    reference_features.cpp
  DEPS
    forestpilot::vision
    opencv_imgproc
    opencv_video
    nlohmann_json::nlohmann_json
  LABELS vision
)

# its own executable: it replaces the global operator new to count allocations
forestpilot_test(vision_allocation_tests
  SOURCES
    allocation_test.cpp
  DEPS
    forestpilot::vision
    opencv_imgproc
    opencv_video
  LABELS vision
)
