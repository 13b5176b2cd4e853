name: hills_nan_wavelength
terrain:
  - {type: hills, x: 0.3, length: 2, amplitude: 0.01,
     wavelength: .nan}
