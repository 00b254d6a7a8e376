<launch>
  <!-- One node of the package with one private parameter, for the bad-parameter tests:
       the node must end at once with an error that names the parameter. -->
  <arg name="type"/>
  <arg name="key"/>
  <arg name="value"/>
  <node name="under_test" pkg="airground_formation" type="$(arg type)" required="true"
        output="screen">
    <param name="$(arg key)" value="$(arg value)"/>
  </node>
</launch>
