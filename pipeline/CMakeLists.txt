# The pipeline: one function per stage (stages.h) and what the stages are made of — the
# experiment loader, training, the detector opened from a bands file, calibration and evaluation
# loops, the live detector, its frame sources and the API a robot links (inspection.h).
wmfc_library(wmfc_pipeline
  SOURCES calibrate.cpp detector.cpp evaluate.cpp experiment.cpp frame_source.cpp inspection.cpp
          live.cpp ros_node.cpp score_cache.cpp shard.cpp stages.cpp train.cpp
  PUBLIC_DEPS wmfc_core wmfc_reading wmfc_models wmfc_losses wmfc_training wmfc_calibration
              wmfc_eval)
# The ROS node (CMakeLists.txt, WMFC_ROS): only ros_node.cpp sees the ROS headers.
set_source_files_properties(ros_node.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON
  SKIP_PRECOMPILE_HEADERS ON)
if(WMFC_HAVE_ROS)
  set_property(SOURCE ros_node.cpp APPEND PROPERTY COMPILE_DEFINITIONS WMFC_HAVE_ROS)
  target_link_libraries(wmfc_pipeline PRIVATE ${WMFC_ROS_LIBRARIES})
endif()
