# Free space: the hand moves the handle along a diagonal and back with no VE force. Useful to see
# the device's own dynamics and friction, and that the observers stay at exactly zero.
name: excalibur_free_hand
duration: 1.0
environment:
  type: free
hand:
  setpoint:
    - [0.0, 0.0, 0.0, 0.0]
    - [0.4, 0.03, 0.02, 0.01]
    - [0.8, 0.0, 0.0, 0.0]
