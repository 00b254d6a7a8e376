cmake_minimum_required(VERSION 3.0.2)
project(airground_formation)

find_package(catkin REQUIRED COMPONENTS
  geometry_msgs
  message_generation
  sensor_msgs
  std_msgs
  visualization_msgs
)

# The ROS-free library in src/airground_formation (see setup.py).
catkin_python_setup()

add_message_files(
  FILES
  AttitudeCommand.msg
  ControlStep.msg
  FormationError.msg
  FormationState.msg
  LinkStatus.msg
  MocapStatus.msg
  ObstacleArray.msg
  ObstacleDistances.msg
)

generate_messages(
  DEPENDENCIES
  geometry_msgs
  sensor_msgs
  std_msgs
  visualization_msgs
)

catkin_package(
  CATKIN_DEPENDS geometry_msgs message_runtime sensor_msgs std_msgs visualization_msgs
)

# Nodes: thin rospy shells over the library; the stub is a plain process.
catkin_install_python(PROGRAMS
  nodes/drone_controller
  nodes/formation_monitor
  nodes/formation_supervisor
  nodes/ground_controller
  nodes/jammer_script
  nodes/mocap_relay
  nodes/obstacles
  nodes/stub
  nodes/tcp_bridge
  nodes/teleop_joy
  nodes/teleop_keyboard
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)

install(DIRECTORY config launch
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
)

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  # The suite runs them through pytest (test/integration); catkin run_tests runs them too.
  add_rostest(test/rostest/formation_triangle_top.test)
  add_rostest(test/rostest/formation_line_segment.test)
  add_rostest(test/rostest/formation_triangle_right.test)
  add_rostest(test/rostest/faster_than_real_time.test)
  add_rostest(test/rostest/no_apf_halt.test)
  add_rostest(test/rostest/teleop.test)
  add_rostest(test/rostest/avoid_cones.test)
  add_rostest(test/rostest/avoid_cones_swapped.test)
  add_rostest(test/rostest/jammer_script.test)
  add_rostest(test/rostest/fault_dropout_drone.test)
  add_rostest(test/rostest/fault_dropout_g1.test)
  add_rostest(test/rostest/fault_bad_poses.test)
  add_rostest(test/rostest/fault_link_loss.test)
  add_rostest(test/rostest/fault_respawn.test)
  add_rostest(test/rostest/start_skew_estop.test)
  add_rostest(test/rostest/start_no_barrier.test)
  add_rostest(test/rostest/start_bridge_late.test)
  add_rostest(test/rostest/fault_mocap_pause.test)
  add_rostest(test/rostest/supervisor_resubscribe.test)
  add_rostest(test/rostest/jetbot_ros_backend.test)
  add_rostest(test/rostest/safe_deadlock_pair.test)
  add_rostest(test/rostest/delay_certified_120ms.test)
  add_rostest(test/rostest/delay_paper_120ms.test)
endif()
