// animotion line protocol, version 1 -- reference board (see docs/line-protocol.md)
//
// One line per frame from the host:  F <seq> <ms> <ch>:<value> ...*HH\n
// HH = XOR of every byte before '*'. Channels 0..7 drive hobby servos (value =
// pulse width in microseconds), channels 8 and 9 drive the two wheel motors
// through an H-bridge (value = signed PWM, -255..255). Edit the pin tables for
// your board. If no frame arrives for WATCHDOG_MS, the wheels stop.
//
// Pins for an Uno (the same as examples/arduino/animotion_pet): Servo.h takes
// Timer1, which disables analogWrite (PWM) on pins 9 and 10 whether or not a
// servo is on them, so the wheels' PWM is on pins 5 and 6 (Timer0) and the
// servos use 9 and 10 among others.

#include <Servo.h>

const long BAUD = 115200;
const unsigned long WATCHDOG_MS = 250;

const uint8_t N_SERVOS = 8;
const uint8_t SERVO_PINS[N_SERVOS] = {2, 3, 4, 7, 8, 9, 10, 12};
Servo servos[N_SERVOS];
bool attached[N_SERVOS];

// wheel channel 8 and 9: PWM pin, direction pin
const uint8_t WHEEL_PWM[2] = {5, 6};  // not 9 or 10: Servo.h takes Timer1
const uint8_t WHEEL_DIR[2] = {A0, A1};

char line[160];
uint8_t len = 0;
bool overflow = false;
unsigned long lastFrame = 0;

void setWheel(uint8_t w, int v) {
  v = constrain(v, -255, 255);
  digitalWrite(WHEEL_DIR[w], v < 0 ? HIGH : LOW);
  analogWrite(WHEEL_PWM[w], abs(v));
}

void stopWheels() {
  setWheel(0, 0);
  setWheel(1, 0);
}

void releaseServos() {
  for (uint8_t i = 0; i < N_SERVOS; i++) {
    if (attached[i]) { servos[i].detach(); attached[i] = false; }
  }
}

void setChannel(long ch, long value) {
  if (ch >= 0 && ch < N_SERVOS) {
    if (!attached[ch]) { servos[ch].attach(SERVO_PINS[ch]); attached[ch] = true; }
    servos[ch].writeMicroseconds(constrain(value, 500, 2500));
  } else if (ch == 8 || ch == 9) {
    setWheel(ch - 8, value);
  } else {
    Serial.println(F("E 2 unknown channel"));
  }
}

// Returns the index of '*' if the checksum matches, else -1.
int checkLine() {
  char *star = strrchr(line, '*');
  if (star == NULL || strlen(star) < 3) return -1;
  uint8_t x = 0;
  for (char *p = line; p < star; p++) x ^= (uint8_t)*p;
  uint8_t want = (uint8_t)strtol(star + 1, NULL, 16);
  return x == want ? (int)(star - line) : -1;
}

void handleLine() {
  int end = checkLine();
  if (end < 0) { Serial.println(F("E 1 bad checksum")); return; }
  line[end] = '\0';
  char *p = line;
  char cmd = *p++;
  if (cmd == 'H') {
    Serial.println(F("OK animotion-line 1"));
  } else if (cmd == 'K') {
    stopWheels();
    releaseServos();
  } else if (cmd == 'F') {
    strtol(p, &p, 10);  // seq
    strtol(p, &p, 10);  // period in ms (a smoother board could interpolate over it)
    while (*p) {
      long ch = strtol(p, &p, 10);
      if (*p != ':') break;
      long value = strtol(p + 1, &p, 10);
      setChannel(ch, value);
    }
    lastFrame = millis();
  }
}

void setup() {
  Serial.begin(BAUD);
  for (uint8_t w = 0; w < 2; w++) { pinMode(WHEEL_PWM[w], OUTPUT); pinMode(WHEEL_DIR[w], OUTPUT); }
  stopWheels();
}

void loop() {
  while (Serial.available()) {
    char c = Serial.read();
    if (c == '\n') {
      line[len] = '\0';
      if (overflow) Serial.println(F("E 3 line too long"));
      else if (len > 0) handleLine();
      len = 0;
      overflow = false;
    } else if (c != '\r') {
      if (len < sizeof(line) - 1) line[len++] = c; else overflow = true;
    }
  }
  if (lastFrame != 0 && millis() - lastFrame > WATCHDOG_MS) {
    stopWheels();  // the host went quiet: wheels first
    lastFrame = 0;
  }
}
