extrinsics:
  '836212060125': !!python/tuple
  - 1
  - 0
  - 0
  - 0.1
master: '840412060917'
