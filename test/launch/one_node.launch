<launch>
  <!-- One node of the package with one private parameter, for the bad-parameter tests:
       the node must end at once with an error that names the parameter. -->
  <arg name="type"/>
  <arg name="key"/>
  <arg name="value"/>
  <arg name="yaml" default="false" doc="set the parameter from YAML (lists, mappings)"/>
  <arg name="key_file" default="$(optenv AIRGROUND_KEY_FILE)" doc="tcp_bridge: its ~key_file (the tests' key), so that the parameter under test is what ends it; empty: none, the bridge refuses to start"/>
  <node name="under_test" pkg="airground_formation" type="$(arg type)" required="true"
        output="screen">
    <param unless="$(arg yaml)" name="$(arg key)" value="$(arg value)"/>
    <rosparam if="$(arg yaml)" param="$(arg key)" subst_value="true">$(arg value)</rosparam>
    <param if="$(eval arg('type') == 'tcp_bridge' and arg('key') not in ('key_file', 'insecure') and arg('key_file') != '')"
           name="key_file" value="$(arg key_file)"/>
  </node>
</launch>
