<?xml version='1.0' encoding='UTF-8'?>
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="sea_control" containers="1">
   <Container>
   <DockSplitter orientation="-" sizes="0.142857;0.142857;0.142857;0.142857;0.142857;0.142857;0.142857" count="7">
    <DockArea name="Torque tracking [N or N m]">
     <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/sea/controller_state/setpoint/position" color="#1f77b4"/>
       <curve name="/sea/controller_state/spring_torque/position" color="#d62728"/>
       <curve name="/sea/joint_states/actuator/effort" color="#2ca02c"/>
       <curve name="/sea/controller_state/command/position" color="#ff7f0e"/>
     </plot>
    </DockArea>
    <DockArea name="MRAC B_hat">
     <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/sea/controller_state/b_hat/position" color="#1f77b4"/>
     </plot>
    </DockArea>
    <DockArea name="MRAC K_hat">
     <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/sea/controller_state/k_hat/position" color="#1f77b4"/>
     </plot>
    </DockArea>
    <DockArea name="MRAC J_hat">
     <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/sea/controller_state/j_hat/position" color="#1f77b4"/>
     </plot>
    </DockArea>
    <DockArea name="E_P and the iPC region [J]">
     <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/sea/passivity_state/energy/position" color="#1f77b4"/>
       <curve name="/sea/passivity_state/e_lower/position" color="#d62728"/>
       <curve name="/sea/passivity_state/e_upper/position" color="#2ca02c"/>
     </plot>
    </DockArea>
    <DockArea name="iPC blend f">
     <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/sea/passivity_state/f/position" color="#1f77b4"/>
     </plot>
    </DockArea>
    <DockArea name="Loop timing: sample interval [s]">
     <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
       <curve name="/sea/controller_state/sample_interval/position" color="#1f77b4"/>
     </plot>
    </DockArea>
   </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins>
  <plugin ID="DataLoad MCAP"/>
  <plugin ID="ROS2 Topic Subscriber">
   <use_header_stamp value="true"/>
   <selected_topics><topic name="/sea/controller_state"/><topic name="/sea/joint_states"/><topic name="/sea/passivity_state"/></selected_topics>
  </plugin>
 </Plugins>
</root>
