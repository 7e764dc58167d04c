// The pet robot running by itself on an Arduino: the plan, not frames (docs/export-c.md).
//
// First generate its library into this folder (the pet fits an Uno's 2 KB of RAM
// without tempo matching; on a Mega 2560 leave --no-tempo out):
//
//     animotion export pet.act --target c --no-tempo -o examples/arduino/animotion_pet/
//
// Hardware (as the line-protocol sketch, examples/arduino/animotion_line): DOFs 0..7
// are hobby servos (Servo.h), 8 and 9 the wheel motors through an H-bridge. Servo.h
// takes Timer1, so the wheels' PWM is on pins 5 and 6 (Timer0). Four buttons to
// ground select behaviours; the last one is STOP: the wheels stop at once and the
// pet eases to rest. Or type on the serial line (115200 baud):
//     s <behaviour> [level]   select        r         rest
//     i <input> <value>       set an input  k         stop (as the STOP button)
// with the numbers from anim.h (ANIM_BEHAVIOUR_HAPPY, ANIM_INPUT_GAZE_X, ...).

#include <Servo.h>
#include "anim.h"

const long BAUD = 115200;
const unsigned long FRAME_MS = 33;  // 30 Hz

const uint8_t N_SERVOS = 8;
const uint8_t SERVO_PINS[N_SERVOS] = {2, 3, 4, 7, 8, 9, 10, 12};
// pulse widths (µs) at normalized 0 and 1, per servo: calibrate these for your figure
const int US_AT_0[N_SERVOS] = {1000, 1000, 1000, 1000, 1000, 1000, 1000, 1000};
const int US_AT_1[N_SERVOS] = {2000, 2000, 2000, 2000, 2000, 2000, 2000, 2000};
const uint8_t WHEEL_PWM[2] = {5, 6};
const uint8_t WHEEL_DIR[2] = {A0, A1};

const uint8_t N_BUTTONS = 4;
const uint8_t BUTTON_PINS[N_BUTTONS] = {A2, A3, A4, A5};
const int BUTTON_BEHAVIOUR[N_BUTTONS - 1] = {ANIM_BEHAVIOUR_HAPPY, ANIM_BEHAVIOUR_SAD, ANIM_BEHAVIOUR_SLEEPY};

static_assert(ANIM_N_DOFS == 10, "this sketch drives the pet's 10 DOFs: edit the pin tables for another plan");

Servo servos[N_SERVOS];
float frame[ANIM_N_DOFS];
unsigned long start, next;
bool lastButton[N_BUTTONS];
char line[32];
uint8_t len = 0;

void setWheel(uint8_t w, float v) {  // v in [-1, 1]: anim_step keeps it inside the DOF's range
  int pwm = (int)(v * 255.0f);
  digitalWrite(WHEEL_DIR[w], pwm < 0 ? HIGH : LOW);
  analogWrite(WHEEL_PWM[w], abs(pwm));
}

void stopNow() {  // wheels first, then let the pet ease to its rest pose
  setWheel(0, 0.0f);
  setWheel(1, 0.0f);
  anim_rest();
}

void handleLine() {
  char *p = line;
  char cmd = *p++;
  if (cmd == 's') {
    long b = strtol(p, &p, 10);
    float level = *p ? (float)strtod(p, &p) : 1.0f;
    anim_select_level((int)b, level);  // level 0 lowers it, as a release
  } else if (cmd == 'i') {
    long i = strtol(p, &p, 10);
    anim_set_input((int)i, (float)strtod(p, &p));
  } else if (cmd == 'r') {
    anim_rest();
  } else if (cmd == 'k') {
    stopNow();
  } else {
    Serial.println(F("? s <behaviour> [level] | i <input> <value> | r | k"));
  }
}

void readSerial() {
  while (Serial.available()) {
    char c = Serial.read();
    if (c == '\n' || c == '\r') {
      line[len] = '\0';
      if (len > 0) handleLine();
      len = 0;
    } else if (len < sizeof(line) - 1) {
      line[len++] = c;
    }
  }
}

void readButtons() {
  for (uint8_t i = 0; i < N_BUTTONS; i++) {
    bool down = digitalRead(BUTTON_PINS[i]) == LOW;
    if (down && !lastButton[i]) {
      if (i == N_BUTTONS - 1) stopNow();
      else anim_select(BUTTON_BEHAVIOUR[i]);
    }
    lastButton[i] = down;
  }
}

void setup() {
  Serial.begin(BAUD);
  for (uint8_t w = 0; w < 2; w++) { pinMode(WHEEL_PWM[w], OUTPUT); pinMode(WHEEL_DIR[w], OUTPUT); }
  setWheel(0, 0.0f);
  setWheel(1, 0.0f);
  for (uint8_t i = 0; i < N_BUTTONS; i++) pinMode(BUTTON_PINS[i], INPUT_PULLUP);
  for (uint8_t s = 0; s < N_SERVOS; s++) servos[s].attach(SERVO_PINS[s]);
  anim_init(0);  // the seed: the same one gives the same motion as `animotion render --seed 0`
  anim_select(ANIM_BEHAVIOUR_ALIVE);
  start = next = millis();
}

void loop() {
  readSerial();  // commands act at the last frame's time, as in the Python runtime
  readButtons();
  if ((long)(millis() - next) < 0) return;
  next += FRAME_MS;
  anim_step((millis() - start) / 1000.0f, frame);
  for (uint8_t s = 0; s < N_SERVOS; s++)
    servos[s].writeMicroseconds(US_AT_0[s] + (int)((US_AT_1[s] - US_AT_0[s]) * frame[s]));
  setWheel(0, frame[ANIM_DOF_LEFTWHEEL]);
  setWheel(1, frame[ANIM_DOF_RIGHTWHEEL]);
}
