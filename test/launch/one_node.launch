<launch>
  <!-- One node of the package with one private parameter, for the bad-parameter tests:
       the node must end at once with an error that names the parameter. -->
  <arg name="type"/>
  <arg name="key"/>
  <arg name="value"/>
  <arg name="yaml" default="false" doc="set the parameter from YAML (lists, mappings)"/>
  <node name="under_test" pkg="airground_formation" type="$(arg type)" required="true"
        output="screen">
    <param unless="$(arg yaml)" name="$(arg key)" value="$(arg value)"/>
    <rosparam if="$(arg yaml)" param="$(arg key)" subst_value="true">$(arg value)</rosparam>
  </node>
</launch>
