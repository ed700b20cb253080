# The losses use only the abstract Tokenizer interface (models/tokenizer.h), so they do not link
# wmfc_models; callers pass in the tokenizer they built.
wmfc_library(wmfc_losses
  SOURCES
    composite.cpp lpips.cpp perceptual.cpp pixel_terms.cpp pixel_terms_kernel.cpp reconstruction.cpp
    ssim.cpp
  PUBLIC_DEPS
    wmfc_core)
