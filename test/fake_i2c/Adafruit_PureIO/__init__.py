"""A fake of adafruit-pureio for the tests: only ``smbus``, an I2C bus in memory with the
JetBot's motor HAT on it (test/fake_i2c/README.md)."""
