"""What a flash file holds, read independently of the bootloader: the image's
bytes at the application region, the descriptor's fields (firmware/boot/boot.h),
the bus key's slot and zlib's CRC-32; and what flashing costs on the bus."""
import struct
import zlib

BASE, SIZE, SECTOR, APP = 0x08000000, 512 * 1024, 2048, 0x08008000
DESC = SIZE - SECTOR  # file offset of the descriptor
KEY_SLOT = APP - BASE - SECTOR  # file offset of the bus key's slot: the bootloader region's last page


def slot_key(flash_bytes):
    """the bus key the slot holds (firmware/boot/boot_key.c: magic "KEY1", the key, CRC-32 of the key XOR
    magic), or None"""
    magic, = struct.unpack_from("<I", flash_bytes, KEY_SLOT)
    key = flash_bytes[KEY_SLOT + 4:KEY_SLOT + 20]
    check, = struct.unpack_from("<I", flash_bytes, KEY_SLOT + 20)
    return key if magic == 0x3159454B and check == zlib.crc32(key) ^ magic else None


def committed(flash_bytes, img):
    """the descriptor says img is the application, and the region holds img"""
    magic, addr, size, crc, check = struct.unpack_from("<5I", flash_bytes, DESC)
    ok = (magic == 0x544E4442 and addr == APP and size == len(img) and crc == zlib.crc32(img)
          and check == (~(magic ^ addr ^ size ^ crc)) & 0xFFFFFFFF)
    return ok and flash_bytes[APP - BASE:APP - BASE + len(img)] == img


def frame_bits(dlc):
    """a classic CAN data frame, 11-bit id, at its worst-case stuffing (docs/protocol.md): 135 bits for 8 bytes"""
    return 47 + 8 * dlc + (33 + 8 * dlc) // 4


def payload_share(image_bytes, dlcs):
    """image bytes per bus-second against classic CAN's payload limit (8 bytes per longest frame)"""
    return image_bytes * frame_bits(8) / 8 / sum(frame_bits(n) for n in dlcs)
