// placeholder: being written
#include "boregrid/boregrid.h"
