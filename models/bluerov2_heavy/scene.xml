<mujoco model="bluerov2_heavy scene">
  <include file="bluerov2_heavy.xml"/>
  <option timestep="0.01" integrator="RK4" density="1000" viscosity="0" gravity="0 0 0"/>
</mujoco>
