<mujoco model="remus100 scene">
  <include file="remus100.xml"/>
  <option timestep="0.01" integrator="RK4" density="1000" viscosity="0" gravity="0 0 0"/>
</mujoco>
