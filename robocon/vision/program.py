"""The vision laptop's program (Eee PC, Linux): its serial side (thesis 3.6.3, 7.3).

The program's serial thread answers the main board's status query with the
laptop's state and the number of frames processed. The frame pipeline
(Localize, SearchBox, AvoidCollison of 7.3) arrives with the vision issue; until
then the laptop reports state idle and sends no results, as the real one does
before its camera thread starts.
"""

from robocon.protocols import vision

COM1_DIVISOR_115200 = 1  # 1.8432 MHz UART clock / (16 * 115200)
LSR_DR, LSR_THRE = 0x01, 0x20
STATE_IDLE = 0


class VisionProgram:
    def __init__(self, chip, rom=None):
        self.r = chip.regs
        self.state = STATE_IDLE
        self.frames = 0
        self.queries = 0
        self._parser = vision.Parser()

    def OpenAdrPort(self):
        """7.3's Linux port: 115200 8N1, FIFOs on."""
        r = self.r
        r.LCR = 0x83
        r.DLL = COM1_DIVISOR_115200
        r.DLM = 0
        r.LCR = 0x03
        r.FCR = 0x07

    def WriteAdrPort(self, data: bytes):
        r = self.r
        for value in data:
            yield lambda: r.LSR & LSR_THRE
            r.THR = value

    def main(self):
        r = self.r
        self.OpenAdrPort()
        while True:
            yield lambda: r.LSR & LSR_DR
            packet = self._parser.feed(r.RBR)
            if packet is not None and packet[0] == vision.TYPE_STATUS_QUERY:
                self.queries += 1
                reply = vision.encode(vision.TYPE_STATUS, vision.status_payload(self.state, self.frames))
                yield from self.WriteAdrPort(reply)

    def report(self) -> dict:
        return {"state": self.state, "frames": self.frames, "queries": self.queries}
