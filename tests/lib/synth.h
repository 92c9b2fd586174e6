#pragma once
#include <boregrid/boregrid.h>
