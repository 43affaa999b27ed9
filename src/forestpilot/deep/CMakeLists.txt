#The learner on pixels(a convolutional network, LibTorch : Debian's libtorch-dev, CPU). The only
#layer that includes torch's headers: torch is a private dependency, so the layers and programs
#above compile without them(they link it).
find_package(Torch REQUIRED CONFIG)

    forestpilot_layer(deep SOURCES network.cpp cnn_policy.cpp cnn_learner.cpp PUBLIC_DEPS
                          forestpilot::learning PRIVATE_DEPS torch opencv_imgproc opencv_imgcodecs
                              NO_PCH)
