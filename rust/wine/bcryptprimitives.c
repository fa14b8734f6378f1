/* A stand-in for Windows' bcryptprimitives.dll, for running the cross-compiled tests under
 * Debian bookworm's Wine 8.0, which lacks that DLL: Rust's standard library (1.78 and later)
 * imports ProcessPrng from it for HashMap seeds, so every Rust .exe fails to start there
 * ("Library bcryptprimitives.dll ... not found", status c0000135). ProcessPrng fills a
 * buffer with random bytes; this one asks RtlGenRandom (advapi32's SystemFunction036),
 * which Wine 8.0 has. `make test-windows` builds it into its private Wine prefix only: it
 * is never shipped, and real Windows (8 and later) has its own. */
#include <windows.h>

BOOLEAN WINAPI SystemFunction036(PVOID buffer, ULONG length); /* RtlGenRandom */

BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T len)
{
    while (len > 0) {
        ULONG n = len > 0x40000000 ? 0x40000000 : (ULONG)len;
        if (!SystemFunction036(data, n))
            return FALSE;
        data += n;
        len -= n;
    }
    return TRUE;
}
