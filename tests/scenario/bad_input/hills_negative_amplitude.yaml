name: hills_negative_amplitude
terrain:
  - type: hills
    x: 0.3
    length: 2
    amplitude: -0.01
    wavelength: 0.5
