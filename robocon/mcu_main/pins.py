"""Pin assignments of the main board (LPC2138), as the C's #defines.

The wiring file (robocon/sim/wiring.toml) must name the same pins; a test checks
that the two agree.
"""

RS485_DE = 1 << 10  # P0.10: RS-485 transceiver driver/receiver enable (3.4.2)
MAIN_READY = 1 << 22  # P0.22 -> navigation board "main ready" (4.2.1)
NAV_DATA_READY_PIN = 1 << 16  # P0.16 = EINT0 <- navigation board data ready
FIBRE_PINS = (1 << 4, 1 << 5, 1 << 6)  # P0.4-6 <- BF4R sensors 1 (front), 2 (left), 3 (right)
