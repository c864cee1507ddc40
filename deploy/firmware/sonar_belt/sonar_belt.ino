// Wayfinder sonar belt: four MaxBotix LV-MaxSonar-EZ0 read in turn, one $WFSON line per sweep.
//
// Wiring (Arduino Micro / Leonardo, 5 V): sensor k's AN output to A0..A3, its RX pin to digital
// pins 4..7. Sensors are triggered in two pairs (RX high for 20 us): the outer two, which face away
// from each other, then the inner two, so a ping is not heard by its neighbour (crosstalk). The analog
// output is Vcc/512 per inch: with a 10-bit ADC referenced to Vcc one count is half an inch.
//
// Output on USB serial and on Serial1 (HC-05 Bluetooth SPP, /dev/rfcomm0 on the backpack), 57600 baud:
//   $WFSON,<seq>,<left_mm>,<centre_left_mm>,<centre_right_mm>,<right_mm>*<XOR checksum, 2 hex>\r\n
// 0 means no echo. Two 50 ms ranging cycles per sweep: 10 sweeps per second.

const uint8_t kSensors = 4;
const uint8_t kAnalogPins[kSensors] = {A0, A1, A2, A3};
const uint8_t kTriggerPins[kSensors] = {4, 5, 6, 7};
const unsigned long kRangeCycleMs = 50;  // LV-EZ: 49 ms per reading
const unsigned int kMaxRangeMm = 6450;   // EZ0 reports 254 in when nothing echoes

unsigned long seq = 0;
unsigned int ranges[kSensors];

unsigned int toMillimetres(unsigned long counts) {
  unsigned long mm = counts * 127UL / 10UL;  // half an inch (12.7 mm) per count
  return mm >= kMaxRangeMm ? 0 : (unsigned int)mm;
}

void rangePair(uint8_t a, uint8_t b) {
  digitalWrite(kTriggerPins[a], HIGH);
  digitalWrite(kTriggerPins[b], HIGH);
  delayMicroseconds(20);
  digitalWrite(kTriggerPins[a], LOW);
  digitalWrite(kTriggerPins[b], LOW);
  delay(kRangeCycleMs);
  ranges[a] = toMillimetres(analogRead(kAnalogPins[a]));
  ranges[b] = toMillimetres(analogRead(kAnalogPins[b]));
}

void sendLine(Stream &out, const char *line) {
  out.print(line);
  out.print("\r\n");
}

void setup() {
  for (uint8_t k = 0; k < kSensors; k++) {
    pinMode(kTriggerPins[k], OUTPUT);
    digitalWrite(kTriggerPins[k], LOW);
  }
  Serial.begin(57600);
  Serial1.begin(57600);
  delay(250);  // sensors calibrate on their first reading after power-up
}

void loop() {
  rangePair(0, 3);
  rangePair(1, 2);
  char body[64];
  snprintf(body, sizeof body, "WFSON,%lu,%u,%u,%u,%u", seq++, ranges[0], ranges[1], ranges[2], ranges[3]);
  uint8_t cs = 0;
  for (const char *p = body; *p; p++) cs ^= (uint8_t)*p;
  char line[72];
  snprintf(line, sizeof line, "$%s*%02X", body, cs);
  sendLine(Serial, line);
  sendLine(Serial1, line);
}
