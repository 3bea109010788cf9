# Every entity of the current trial, as the world simulator sees it.

std_msgs/Header header    # stamp = sim time of the world step, frame_id = "map"
uint32 trial_index        # trial this snapshot belongs to (0-based)
Entity[] entities
