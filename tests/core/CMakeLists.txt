wmfc_test(test_core
  SOURCES config_test.cpp artifacts_test.cpp video_test.cpp manifest_test.cpp parallel_test.cpp
          tensor_test.cpp zip_archive_test.cpp distributed_test.cpp runtime_test.cpp classes_test.cpp
          image_test.cpp
  DEPS wmfc_core)
# ROS bags (core/ros_bag.h), on a bag written by Debian's python3-rosbag; the test binary runs
# wmfc_pipeline's frame source on it too.
wmfc_test(test_ros_bag
  SOURCES ros_bag_test.cpp
  DEPS wmfc_pipeline)
# ROS 2 bags in MCAP (core/mcap.h), on files written by @mcap/core under node
# (tests/core/mcap_writer, its npm packages installed by scripts/install_deps.sh).
wmfc_test(test_mcap
  SOURCES mcap_test.cpp
  DEPS wmfc_pipeline)
