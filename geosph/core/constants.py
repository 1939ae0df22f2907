"""Physical constants, each defined once."""

#: standard gravity [m/s^2]; it acts along -y
GRAVITY = 9.81
