# OptiTrack over NatNet and the recorder, nothing else: records Motive's stream for a fixed time.
# The black-box contract test (tests/integration/test_natnet_role.py) runs it against a fake server:
#   blockcopy run configs/natnet-only.yaml --set roles.optitrack.natnet.command_port=P \
#     --set roles.optitrack.natnet.data_port=Q --set session.duration_s=5
# Also what a lab uses to record pivot and screen calibration takes (see docs/devices.md).
session:
  study: blockcopy-natnet
  participant: CAL01
  output_dir: recordings
  duration_s: 30
  trials:
    - {name: take1, seed: 0}

roles:
  recorder:
  optitrack:
    backend: natnet
    rigid_body: robot        # a name from Motive's model definitions, or a streaming id (int)
    natnet:
      mode: unicast
      server: 127.0.0.1
      command_port: 1510
      data_port: 1511
      local_address: 127.0.0.1
