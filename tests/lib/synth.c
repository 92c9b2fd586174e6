/* placeholder */
#include "synth.h"
