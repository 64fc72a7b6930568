color:
  fx: 616.0
  fy: 616.0
  ppx: 320.0
  ppy: 240.0
depth:
  fx: 380.0
