"""Generated URDF files of the treadmill walker (installed as ``toe_env.urdf``)."""
