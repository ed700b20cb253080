wmfc_test(test_losses
  SOURCES
    composite_test.cpp perceptual_test.cpp pixel_terms_test.cpp reconstruction_test.cpp
    ssim_test.cpp
  DEPS wmfc_losses)
