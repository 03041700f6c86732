# The control core's sources, for every build of it (the host's float, fixed and double libraries in
# firmware/CMakeLists.txt, the Cortex-M images in firmware/target): one list.
set(TANDEM_CORE_SOURCES ctl_traj.c ctl_params.c ctl_observer.c ctl_coop.c ctl_laws.c ctl_ctrl.c ctl_config.c
    ctl_request.c ctl_mode.c ctl_preflight.c)
