"""The ankle robot's hardware: the wire protocol, its transports, the simulated DAQ, the real-time host."""
