"""The device as a closed-loop mechanism: parameters, URDF generation, loading, closed-form
kinematics, numeric closure and the spring-deformation workspace."""
