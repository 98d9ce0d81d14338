"""Devices the runtime loop talks to: master devices over UDP in the CRTK conventions.

* :mod:`.crtk`: the messages (encode, decode, check; ``docs/devices.md``);
* :mod:`.udp`: a non-blocking UDP endpoint and the loopback-by-default address rule;
* :mod:`.sim_device`: the simulated haptic device (``flexteleop device sim``).
"""
